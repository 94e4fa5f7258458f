"""`colcon test` of this package: its manifest names what it imports, its console scripts resolve
(tests/package_checks.py). The behaviour of the whole is the repository's suite: `make test`."""

import pathlib
import sys

PACKAGE = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(PACKAGE.parents[2] / 'tests'))
from package_checks import checks_for  # noqa: E402

test_the_manifest_names_every_package_it_imports, test_every_console_script_resolves = checks_for(PACKAGE)
