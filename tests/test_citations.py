"""The model is cited from docs/model.md, a file every clone has: no comment, docstring or doc
cites "the spec", a "spec §N" or a file outside the repository."""

from __future__ import annotations

import re
import subprocess

import pytest
from conftest import ROOT

pytestmark = pytest.mark.fast

OUTSIDE = re.compile(r"\b[Ss]pec\b ?§|\bthe spec\b|spec/physics|/work/shared|shared notes")


def test_no_citation_of_a_file_outside_the_repository():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    found = []
    for name in tracked:
        if name == "tests/test_citations.py" or not name.endswith((".py", ".md", ".yaml")):
            continue
        text = (ROOT / name).read_text(errors="replace")
        found += [f"{name}:{n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]
    assert not found, "\n".join(found)


def test_model_md_numbers_every_equation_the_code_cites():
    model = (ROOT / "docs" / "model.md").read_text()
    for n in range(1, 11):
        assert re.search(rf"\(S{n}\)\s*$", model, re.M), f"(S{n}) is not numbered in docs/model.md"
    for section in range(1, 8):
        assert f"## §{section} " in model
