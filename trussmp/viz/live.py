"""A live meshcat server: its own process on 127.0.0.1 that ends with this one, and its visualizer."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from ..errors import TrussmpError
from ._meshcat import ViewerWindow, meshcat

log = logging.getLogger(__name__)

LOCALHOST = "127.0.0.1"


def start_server(host: str = LOCALHOST) -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server (``meshcat_server.py``): ``(process, zmq_url, web_url)``.

    The web server listens on ``host`` only, ZMQ on 127.0.0.1; the process has its own
    session (Ctrl-C in a terminal does not reach it) and ends when this process ends,
    even by SIGKILL (it watches a pipe from us; on Linux also PR_SET_PDEATHSIG).
    """
    script = Path(__file__).with_name("meshcat_server.py")
    cmd = [sys.executable, "-u", str(script), "--host", str(host), "--parent", str(os.getpid())]
    if threading.current_thread() is threading.main_thread():
        cmd.append("--pdeathsig")  # the death signal follows the spawning thread: only the main one lives on
    env = dict(os.environ)
    meshcat_root = str(Path(meshcat.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_root, env.get("PYTHONPATH")) if p)
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    assert proc.stdout is not None and proc.stderr is not None
    urls: dict[str, str] = {}
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if not line and proc.poll() is not None:
            err = proc.stderr.read().decode("utf-8", "replace").strip().splitlines()
            proc.wait()
            raise TrussmpError(f"the meshcat server exited with code {proc.returncode}"
                               + (f": {err[-1][:200]}" if err else ""))
        key, sep, value = line.partition("=")
        if sep and key in ("zmq_url", "web_url"):
            urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"]


class _ServerWindow(ViewerWindow):
    """meshcat's window with its own server process, without printing the URL."""

    def __init__(self, host: str = LOCALHOST) -> None:
        self.server_proc, self.zmq_url, self.web_url = start_server(host)
        for stream in (self.server_proc.stdout, self.server_proc.stderr):
            threading.Thread(target=_drain, args=(stream,), daemon=True).start()
        self.connect_zmq()


def _drain(stream: Any) -> None:
    """Read a server pipe to its end so the server never blocks on a full pipe."""
    try:
        for line in iter(stream.readline, b""):
            log.debug("meshcat-server: %s", line.decode("utf-8", "replace").rstrip())
    except (OSError, ValueError):
        pass


class LiveViewer:
    """A running meshcat server on 127.0.0.1 (or ``host``) and its visualizer; a context manager.

    ``url`` is the address the server actually listens on (meshcat takes the next free
    port when the default one is in use). :meth:`close` stops the server process; it
    also ends by itself when this process ends.
    """

    def __init__(self, host: str = LOCALHOST) -> None:
        self._window = _ServerWindow(host)
        self.vis = meshcat.Visualizer(window=self._window)
        self.url: str = self._window.web_url
        self.zmq_url: str = self._window.zmq_url
        self.process = self._window.server_proc
        log.info("meshcat server pid %d at %s", self.process.pid, self.url)

    @property
    def running(self) -> bool:
        return self.process.poll() is None

    def close(self, timeout: float = 5.0) -> None:
        """Terminate the server process and wait for it (kill if it does not stop)."""
        try:
            self._window.zmq_socket.close(linger=0)
        except Exception:  # socket already closed
            pass
        p = self.process
        if p.stdin is not None:
            try:
                p.stdin.close()
            except OSError:
                pass
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=timeout)
            except Exception:
                p.kill()
                p.wait(timeout=timeout)
        for stream in (p.stdout, p.stderr):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    pass

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LiveViewer({self.url!r}, running={self.running})"


__all__ = ["LOCALHOST", "LiveViewer", "start_server"]
