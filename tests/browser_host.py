"""The web server of the browser test: serves Foxglove Studio 1.48's bundle, React, the host page,
a layout and a recorded flight on loopback, as a static web host would.

Two things a plain static server does not do, which the app needs:
- HTTP range requests: the app reads an MCAP file by URL (``ds=remote-file``) in ranges.
- The bundle's WebSocket subprotocol. Studio 1.48's client offers and expects only
  ``foxglove.websocket.v1``, which the foxglove-sdk server of ``run --foxglove`` (0.30) refuses
  with HTTP 400: it speaks the same protocol under the name ``foxglove.sdk.v1``. The one literal
  (``FoxgloveClient.SUPPORTED_SUBPROTOCOL``) is replaced as the bundle is served, so the client
  offers and checks the name the server speaks. Chosen over a proxy that rewrites the handshake:
  nothing stands between the app and the server, and every frame goes as the app sends it. The
  file on disk is untouched.
"""

from __future__ import annotations

import http.server
import pathlib
import re
import threading

HERE = pathlib.Path(__file__).resolve().parent / 'browser'
MODULES = HERE / 'node_modules'
LEGACY = b'FoxgloveClient.SUPPORTED_SUBPROTOCOL = "foxglove.websocket.v1";'
SPOKEN = b'FoxgloveClient.SUPPORTED_SUBPROTOCOL = "foxglove.sdk.v1";'
TYPES = {'.js': 'text/javascript', '.html': 'text/html', '.json': 'application/json', '.wasm': 'application/wasm'}


def bundle_dir() -> pathlib.Path:
    return MODULES / '@foxglove' / 'studio-base' / 'assets'


def installed() -> bool:
    """Whether make test-browser's npm install has run (the bundle, React and the driver)."""
    return (bundle_dir() / 'index.js').is_file() and (MODULES / 'puppeteer-core').is_dir()


class Host:
    """Serves the host page with ``layout`` (a layout's JSON text) and, where given, ``files``
    (URL name -> path: a flight's MCAP) on 127.0.0.1 at a free port, in a thread."""

    def __init__(self, layout: str, files: dict[str, pathlib.Path] | None = None) -> None:
        routes = {
            'index.html': HERE / 'index.html',
            'host.js': HERE / 'host.js',
            'react.js': MODULES / 'react' / 'umd' / 'react.production.min.js',
            'react-dom.js': MODULES / 'react-dom' / 'umd' / 'react-dom.production.min.js',
            **(files or {}),
        }
        bundle = (bundle_dir() / 'index.js').read_bytes()
        if bundle.count(LEGACY) != 1:
            raise RuntimeError(
                f'the bundle does not hold {LEGACY.decode()!r} once: not the Studio 1.48 it was written for'
            )
        self.bundle = bundle.replace(LEGACY, SPOKEN)
        self.layout = layout.encode()
        host = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args) -> None:  # the test reads the page, not the request log
                pass

            def do_GET(self) -> None:
                name = self.path.split('?', 1)[0].lstrip('/') or 'index.html'
                if name == 'favicon.ico':  # none: said so without an error in the page's console
                    self.send_response(204)
                    self.end_headers()
                    return
                if name == 'layout.json':
                    return self.send(host.layout, '.json')
                if name == 'assets/index.js':
                    return self.send(host.bundle, '.js')
                if name.startswith('assets/') and '/' not in name[7:] and (bundle_dir() / name[7:]).is_file():
                    return self.send((bundle_dir() / name[7:]).read_bytes(), pathlib.Path(name).suffix)
                if name in routes:
                    return self.send(routes[name].read_bytes(), routes[name].suffix)
                self.send_error(404)

            def send(self, body: bytes, suffix: str) -> None:
                start, end, status = 0, len(body) - 1, 200
                match = re.fullmatch(r'bytes=(\d*)-(\d*)', self.headers.get('Range', ''))
                if match and (match.group(1) or match.group(2)):
                    if match.group(1):
                        start = int(match.group(1))
                        end = min(int(match.group(2)), end) if match.group(2) else end
                    else:  # the last N bytes
                        start = max(0, len(body) - int(match.group(2)))
                    if start > end:
                        self.send_response(416)
                        self.send_header('Content-Range', f'bytes */{len(body)}')
                        self.end_headers()
                        return
                    status = 206
                self.send_response(status)
                self.send_header('Content-Type', TYPES.get(suffix, 'application/octet-stream'))
                self.send_header('Accept-Ranges', 'bytes')
                self.send_header('Access-Control-Allow-Origin', '*')
                self.send_header('Content-Length', str(end - start + 1))
                if status == 206:
                    self.send_header('Content-Range', f'bytes {start}-{end}/{len(body)}')
                self.end_headers()
                self.wfile.write(body[start : end + 1])

        self.server = http.server.ThreadingHTTPServer(('127.0.0.1', 0), Handler)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> Host:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()

    def url(self, query: str) -> str:
        return f'http://127.0.0.1:{self.port}/index.html?{query}'
