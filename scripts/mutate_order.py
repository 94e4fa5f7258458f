"""A pytest plugin of make mutate: the tests named in ISAC_MUTATE_RUN_LAST (comma-separated test
function names) run after all others. Under `pytest -x` a mutant is killed by the first test that
fails; with the heavy tests last, a mutant that a quick test kills costs only the quick tests.
Which tests run, and so which mutants survive, is unchanged: only their order is."""

from __future__ import annotations

import os

import pytest


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    last = {name for name in os.environ.get('ISAC_MUTATE_RUN_LAST', '').split(',') if name}
    if last:
        items.sort(key=lambda item: getattr(item, 'originalname', item.name) in last)  # stable
