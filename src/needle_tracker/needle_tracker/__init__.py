"""NDI Aurora tracker: coil samples, frame stamps and registration to needle_base (Sec. IX-B)."""
