"""
The simulated CAN bus between processes: a python-can-remote server on loopback.

The server serves a python-can ``virtual`` channel over a websocket bound to
127.0.0.1 only (loopback, no other interface): drives on that channel in the server's process and
clients opening ``interface='remote', channel='ws://127.0.0.1:PORT/'`` in
other processes share one bus. The sim_plant node runs it in a thread
(:func:`serve`); tests run it as its own process (:func:`server_process`).
"""
import contextlib
import socket
import subprocess
import sys
import threading
import time

import can
from can_remote.server import RemoteServer

HOST = '127.0.0.1'


def free_port() -> int:
    """Return a TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def listening(port: int) -> bool:
    """Whether a server accepts connections on 127.0.0.1:``port`` now."""
    with socket.socket() as s:
        return s.connect_ex((HOST, port)) == 0


def url(port: int) -> str:
    """Return what a remote client opens as its channel."""
    return f'ws://{HOST}:{port}/'


def serve(port: int, channel: str) -> RemoteServer:
    """Start a server for the virtual ``channel`` in a daemon thread; ``shutdown()`` stops it."""
    server = RemoteServer(host=HOST, port=port, channel=channel, bustype='virtual')
    threading.Thread(target=server.serve_forever, name='can_server', daemon=True).start()
    return server


@contextlib.contextmanager
def server_process(channel: str, timeout: float = 10.0):
    """
    Run a server process for the virtual ``channel`` on a free port.

    Yields its URL, kills it after.
    """
    port = free_port()
    proc = subprocess.Popen([sys.executable, '-m', 'can_remote', '-i', 'virtual', '-c', channel,
                             '-H', HOST, '-p', str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + timeout
        while True:
            if proc.poll() is not None:
                raise RuntimeError('python-can-remote server exited')
            try:
                can.Bus(interface='remote', channel=url(port)).shutdown()
                break
            except OSError:
                if time.monotonic() > end:
                    raise TimeoutError('python-can-remote server did not come up') from None
                time.sleep(0.05)
        yield url(port)
    finally:
        proc.kill()
        proc.wait()
