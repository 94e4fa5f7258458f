"""scripts/mutate.py's record: which of a recorded run's outcomes a new session may take over."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

pytestmark = pytest.mark.unit

SCRIPT = pathlib.Path(__file__).resolve().parents[1] / 'scripts' / 'mutate.py'


@pytest.fixture(scope='module')
def mutate():
    spec = importlib.util.spec_from_file_location('mutate_script', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fp(source, files):
    return {'source_sha256': source, 'tests_sha256': '+'.join(files.values()), 'test_files_sha256': dict(files)}


def test_outcomes_hold_where_the_module_and_the_tests_they_were_taken_against_are_unchanged(mutate):
    old = fp('s1', {'tests/a.py': 'a1', 'tests/conftest.py': 'c1'})
    assert mutate.seedable(old, old) == 'all'
    # A test file joined the guard list: what the old files killed stays killed, survivors run again.
    assert (
        mutate.seedable(old, fp('s1', {'tests/a.py': 'a1', 'tests/b.py': 'b1', 'tests/conftest.py': 'c1'})) == 'killed'
    )
    # An old test file changed (it may have lost an assertion), or left the list, or the module changed.
    assert mutate.seedable(old, fp('s1', {'tests/a.py': 'a2', 'tests/conftest.py': 'c1'})) is None
    assert mutate.seedable(old, fp('s1', {'tests/b.py': 'b1', 'tests/conftest.py': 'c1'})) is None
    assert mutate.seedable(old, fp('s2', {'tests/a.py': 'a1', 'tests/conftest.py': 'c1'})) is None
    # A record without file-by-file hashes holds only as a whole.
    whole = {'source_sha256': 's1', 'tests_sha256': 'a1+c1'}
    assert mutate.seedable(whole, old) == 'all'
    assert mutate.seedable(whole, fp('s1', {'tests/a.py': 'a1', 'tests/b.py': 'b1', 'tests/conftest.py': 'c1'})) is None
    assert mutate.seedable(None, old) is None


def test_the_fingerprint_names_each_guard_file(mutate):
    got = mutate.fingerprint('sca')
    assert set(got['test_files_sha256']) == {*mutate.MODULES['sca'][1], 'tests/conftest.py'}
