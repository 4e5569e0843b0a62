"""Every async test on uvloop: `python -m pytest -p tests.link.loop_plugin` (pytest-asyncio's
loop-factory hook). Without it the tests run on asyncio's standard loop, as CI does;
`flyer run` itself (the CLI tests' subprocesses) defaults to uvloop either way."""

from collections.abc import Callable, Mapping

import uvloop


def pytest_asyncio_loop_factories(config, item) -> Mapping[str, Callable]:
    return {"uvloop": uvloop.new_event_loop}
