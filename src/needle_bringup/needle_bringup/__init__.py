"""Profiles, graph description and bring-up of the needle steering graph."""
