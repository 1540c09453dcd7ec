"""deploy/: the nginx config of the several-machine setup, run for real on loopback.

The compose file's nginx config is used as it ships; only its listen port and the
upstream list (app containers there, two app servers on 127.0.0.1 here) change.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
import tempfile
import time
import urllib.request
import uuid
from collections.abc import Iterator
from pathlib import Path

import viser
from browser_support import REPO_ROOT, camera_message, free_port, start_app
from cluster_support import established_to
from test_lecture_support import wait_until

DEPLOY = REPO_ROOT / "deploy"


@contextlib.contextmanager
def deploy_nginx(app_ports: list[int]) -> Iterator[int]:
    """nginx with deploy/nginx/nginx.conf in front of ``app_ports``; yields its port."""
    binary = shutil.which("nginx") or "/usr/sbin/nginx"
    prefix = Path(tempfile.mkdtemp(prefix="rdl-deploy-"))
    port = free_port()
    conf = (DEPLOY / "nginx" / "nginx.conf").read_text()
    assert "listen 80;" in conf
    (prefix / "nginx.conf").write_text(conf.replace("listen 80;", f"listen 127.0.0.1:{port};"))
    upstream = (DEPLOY / "nginx" / "upstream.conf").read_text()
    lines = "\n".join(f"    server 127.0.0.1:{p} max_fails=1 fail_timeout=3s;" for p in app_ports)
    upstream = re.sub(r"(?m)^\s*server app\d+:8080.*$\n?", "", upstream)
    upstream = upstream.replace("consistent;\n", f"consistent;\n{lines}\n")
    (prefix / "upstream.conf").write_text(upstream)
    temps = " ".join(
        f"{name}_temp_path {prefix / name};" for name in ("client_body", "proxy", "fastcgi")
    )
    globals_ = f"daemon off; pid {prefix / 'nginx.pid'};"
    # The temp paths are http-level: add them through an include the test owns.
    (prefix / "nginx.conf").write_text(
        (prefix / "nginx.conf").read_text().replace("http {", "http {\n    " + temps, 1)
    )
    subprocess.run(
        [binary, "-t", "-q", "-p", str(prefix), "-c", str(prefix / "nginx.conf"), "-g", globals_],
        check=True,
        timeout=20,
    )
    proc = subprocess.Popen(
        [binary, "-p", str(prefix), "-c", str(prefix / "nginx.conf"), "-g", globals_],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_until(lambda: _listens(port) or proc.poll() is not None, 20, "nginx listening")
        assert proc.poll() is None, "nginx stopped at start"
        yield port
    finally:
        proc.terminate()
        proc.wait(10)


def _listens(port: int) -> bool:
    import socket

    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _open_ws(port: int, cookie: str) -> object:
    from websockets.sync.client import connect

    ws = connect(
        f"ws://127.0.0.1:{port}/",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        additional_headers={"Cookie": f"rdl_route={cookie}"},
        max_size=None,
        open_timeout=30,
    )
    import msgspec

    ws.send(msgspec.msgpack.encode(camera_message()))
    assert isinstance(ws.recv(timeout=60), bytes)  # a viser window came back through nginx
    return ws


def test_deploy_nginx_config_serves_the_app_and_keeps_a_browser_on_its_container() -> None:
    with start_app() as a, start_app() as b, deploy_nginx([a.port, b.port]) as port:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30) as response:
            assert response.status == 200
            cookie = response.headers.get("Set-Cookie", "")
        match = re.match(r"rdl_route=([^;]+);", cookie)
        assert match, cookie
        assert "HttpOnly" in cookie and "SameSite=Strict" in cookie

        # The same route cookie: every websocket lands on the same app server.
        route = match.group(1)
        sockets = [_open_ws(port, route) for _ in range(4)]
        counts = (established_to(a.port), established_to(b.port))
        assert sorted(counts) == [0, 4], counts
        for ws in sockets:
            ws.close()  # type: ignore[attr-defined]
        wait_until(lambda: established_to(a.port) + established_to(b.port) == 0, 20, "closed")

        # Different browsers are spread over both servers.
        sockets = [_open_ws(port, uuid.uuid4().hex) for _ in range(16)]
        assert established_to(a.port) > 0 and established_to(b.port) > 0
        for ws in sockets:
            ws.close()  # type: ignore[attr-defined]
        time.sleep(0.2)


def test_compose_file_names_every_service_and_the_tls_readme_exists() -> None:
    compose = (DEPLOY / "compose.yaml").read_text()
    for service in ("nginx:", "redis:", "postgres:", "app1:", "app2:"):
        assert re.search(rf"(?m)^  {service}", compose), service
    assert "--redis" in compose
    assert '"--db", "postgresql://rdl:' in compose  # polls and progress in the database
    readme = (DEPLOY / "README.md").read_text()
    assert "wss://" in readme and "ssl_certificate" in readme
