"""The version is written once (aspiration.__version__); CITATION.cff and the package metadata agree."""

from __future__ import annotations

import re
from importlib.metadata import version

import pytest
from conftest import ROOT

import aspiration

pytestmark = pytest.mark.fast


def test_citation_and_metadata_carry_the_package_version():
    citation = (ROOT / "CITATION.cff").read_text()
    assert re.search(r"^version: (\S+)$", citation, re.M).group(1) == aspiration.__version__
    assert version("aspiration") == aspiration.__version__
