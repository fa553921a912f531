"""meshcat's web + ZMQ server bound to one address, ending with the process that started it.

Run as a script by :func:`trussmp.viz.live.start_server` (not imported, so starting it
loads only meshcat)::

    python -u meshcat_server.py --host 127.0.0.1 --parent PID [--pdeathsig]

meshcat 0.3.2's own server listens on every interface (its web server is started with
no address); here the web server listens on ``--host`` and ZMQ, which accepts scene
commands, always on 127.0.0.1. The server ends when its parent does, even after a
SIGKILL of the parent: its stdin is a pipe from the parent, whose end of the pipe the
kernel closes when the parent dies (end of file here); on Linux ``--pdeathsig`` also
asks for SIGTERM on the parent's death (PR_SET_PDEATHSIG). Prints ``zmq_url=...`` and
``web_url=...`` lines like meshcat's server.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

ZMQ_HOST = "127.0.0.1"


def _die_with_parent(parent: int, pdeathsig: bool) -> None:
    if pdeathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            pr_set_pdeathsig = 1
            ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before we got here
        os._exit(0)

    def watch() -> None:
        try:
            while sys.stdin.buffer.read(4096):  # the parent never writes; EOF = it has gone
                pass
        except (OSError, ValueError):
            pass
        os._exit(0)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _url_host(host: str) -> str:
    if host in ("", "0.0.0.0", "::"):
        return ZMQ_HOST
    return f"[{host}]" if ":" in host else host


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default=ZMQ_HOST, help="address of the web server (default 127.0.0.1)")
    ap.add_argument("--parent", type=int, required=True, help="pid of the process whose death ends the server")
    ap.add_argument("--pdeathsig", action="store_true", help="Linux: also ask for SIGTERM when the parent dies")
    args = ap.parse_args()
    _die_with_parent(args.parent, args.pdeathsig)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

    web_host = args.host

    class Bridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=web_host, **kw)
            return app

    bridge = Bridge(host=ZMQ_HOST)
    bridge.web_url = f"http://{_url_host(web_host)}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
