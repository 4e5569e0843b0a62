"""One headless chromium for the browser test (Debian's package, driven by playwright
through its executable path: playwright never downloads a browser here).

Module scope, not session: playwright's synchronous API keeps its event loop running in
the thread while it lives, and the asyncio tests that pytest runs after it need none."""

from collections.abc import Iterator
from typing import Any

import pytest
from view_helpers import CHROMIUM_ARGS, need_chromium


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    path = need_chromium()
    sync_api = pytest.importorskip("playwright.sync_api")
    pw = sync_api.sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=path, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
    finally:
        pw.stop()
