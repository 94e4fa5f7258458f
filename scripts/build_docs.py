"""Builds the docs site: docs/ as it is, with README.md as the home page (its links into docs/
made relative to it), then `mkdocs build --strict`, which fails on a broken link or anchor."""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import sys

TOP = pathlib.Path(__file__).resolve().parent.parent
BUILD = TOP / 'build' / 'docs'


def home_page(readme: str) -> str:
    text = readme.replace('](docs/', '](')
    # Files outside docs/ are no pages of the site: their links become plain names.
    return re.sub(r'\[([^\]]+)\]\((LICENSE|[a-z_/]+\.(?:py|yaml|txt))\)', r'`\2`', text)


def main() -> int:
    shutil.rmtree(BUILD, ignore_errors=True)
    shutil.copytree(TOP / 'docs', BUILD)
    (BUILD / 'index.md').write_text(home_page((TOP / 'README.md').read_text()))
    return subprocess.run(
        [sys.executable, '-m', 'mkdocs', 'build', '--strict', '-f', str(TOP / 'mkdocs.yml')],
        cwd=TOP,
        env=dict(os.environ, NO_MKDOCS_2_WARNING='1'),  # material's notice of its successor, on every build
    ).returncode


if __name__ == '__main__':
    sys.exit(main())
