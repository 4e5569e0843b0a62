"""Every async test on flyer's uvloop: `python -m pytest -p tests.link.loop_plugin`
(pytest-asyncio's loop-factory hook; the loop class of flyer.link.runtime, as `flyer run`
uses). Without it the tests run on asyncio's standard loop, as CI does; `flyer run`
itself (the CLI tests' subprocesses) defaults to uvloop either way."""

from collections.abc import Callable, Mapping

from flyer.link.runtime import loop_factory


def pytest_asyncio_loop_factories(config, item) -> Mapping[str, Callable]:
    factory, name = loop_factory("uvloop")
    return {name: factory}
