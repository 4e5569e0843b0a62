"""One headless chromium for the browser tests of this folder (Debian's package, driven by
playwright through its executable path: playwright never downloads a browser here)."""

from collections.abc import Iterator
from typing import Any

import pytest
from view_helpers import CHROMIUM_ARGS, need_chromium


@pytest.fixture(scope="session")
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
