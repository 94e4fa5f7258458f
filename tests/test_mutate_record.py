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


def test_a_test_file_is_compared_by_its_code_where_the_record_has_that(mutate, tmp_path):
    """A docstring or comment corrected, or a line moved, leaves the file's code hash as it was; an
    assertion changed does not. Where the record has code hashes, a file whose prose alone changed
    keeps every outcome (and a new file joined keeps the killed)."""
    test = tmp_path / 'test_x.py'
    test.write_text('"""About x."""\n\n\ndef test_x():\n    """Once."""\n    assert 1 + 1 == 2  # sum\n')
    before = mutate.code_sha256(test)
    test.write_text('"""About x, better."""\n\n\n\ndef test_x():\n    """Twice."""\n\n    assert 1 + 1 == 2\n')
    assert mutate.code_sha256(test) == before
    test.write_text('"""About x."""\n\n\ndef test_x():\n    """Once."""\n    assert 1 + 1 >= 2\n')
    assert mutate.code_sha256(test) != before

    def coded(source, files, code):
        return dict(fp(source, files), test_files_code_sha256=dict(code))

    old = coded('s1', {'tests/a.py': 'a1', 'tests/conftest.py': 'c1'}, {'tests/a.py': 'A', 'tests/conftest.py': 'C'})
    prose = coded('s1', {'tests/a.py': 'a2', 'tests/conftest.py': 'c1'}, {'tests/a.py': 'A', 'tests/conftest.py': 'C'})
    assert mutate.seedable(old, prose) == 'all'
    joined = coded(
        's1',
        {'tests/a.py': 'a2', 'tests/b.py': 'b1', 'tests/conftest.py': 'c1'},
        {'tests/a.py': 'A', 'tests/b.py': 'B', 'tests/conftest.py': 'C'},
    )
    assert mutate.seedable(old, joined) == 'killed'
    code = coded('s1', {'tests/a.py': 'a2', 'tests/conftest.py': 'c1'}, {'tests/a.py': 'A2', 'tests/conftest.py': 'C'})
    assert mutate.seedable(old, code) is None
    # A record without code hashes compares the bytes, as before.
    assert mutate.seedable(fp('s1', {'tests/a.py': 'a1', 'tests/conftest.py': 'c1'}), prose) is None


def test_the_fingerprint_names_each_guard_file(mutate):
    got = mutate.fingerprint('sca')
    assert set(got['test_files_sha256']) == {*mutate.MODULES['sca'][1], 'tests/conftest.py'}
    assert set(got['test_files_code_sha256']) == set(got['test_files_sha256'])
