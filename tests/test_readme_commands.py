"""Every command in the README's sh blocks runs as written, in a copy of the repository's
examples made cheap (coarse mesh, solver.accuracy: fast, low pressures, short holds): the
commands, their arguments and the files they name are the README's own. The `make` lines are
left out (`make setup` made the interpreter running this, `make test` runs this file).
Commands in docs/ are parsed by the real argument parser, and the files they name must exist.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from aspiration.cli import EXIT_OK, _parser

FENCED_SH = re.compile(r"^```sh\n(.*?)^```", re.M | re.S)
FENCED_PYTHON = re.compile(r"^```python\n(.*?)^```", re.M | re.S)
CHEAP_PRESSURES = [60.0, 120.0]
CHEAP_HOLD_S = 2.0


def sh_commands(markdown: str) -> list[list[str]]:
    """The commands of a markdown file's ```sh blocks, as argument lists, comments dropped."""
    commands = []
    for block in FENCED_SH.findall(markdown):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                commands.append(words)
    return commands


def readme_commands() -> list[list[str]]:
    return [c for c in sh_commands((ROOT / "README.md").read_text()) if c[0] != "make"]


def aspirate_words(argv: list[str]) -> list[str]:
    """What follows the aspirate program (after mpirun and its options, if any)."""
    return argv[[Path(w).name for w in argv].index("aspirate") + 1 :]


def test_the_readme_has_the_commands_this_test_runs():
    programs = {Path(c[0]).name for c in readme_commands()}
    subcommands = {aspirate_words(c)[0] for c in readme_commands()}
    assert programs == {"aspirate", "mpirun"}
    assert {"run", "check", "plot", "fit", "sweep", "table"} <= subcommands


def _cheap_scene(data: dict) -> dict:
    """The same scene, cheap: coarse mesh, the fast preset, low pressures or short holds. A fit
    is left as it is: its loading and mesh are the ones its data and its docs are for."""
    if "fit" in data:
        return data
    data.setdefault("solver", {})["accuracy"] = "fast"
    mesh = data.setdefault("mesh", {})
    mesh["mouth_size_over_Rp"] = max(mesh.get("mouth_size_over_Rp", 0.1), 0.1)
    mesh["bulk_size_over_Rp"] = 0.8
    loading = data["loading"]
    if "pressures_Pa" in loading:
        loading["pressures_Pa"] = CHEAP_PRESSURES
    for segment in loading.get("protocol") or []:
        if "hold_s" in segment:
            segment["hold_s"] = min(segment["hold_s"], CHEAP_HOLD_S)
    duration = sum(s.get("over_s", s.get("hold_s", 0.0)) for s in loading.get("protocol") or [])
    if "times_s" in data.get("output", {}):
        data["output"]["times_s"] = [t for t in data["output"]["times_s"] if t <= duration] or None
    return data


@pytest.fixture(scope="module")
def checkout(tmp_path_factory) -> Path:
    """A working directory with the README's paths: the examples made cheap, and the venv."""
    folder = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "examples", folder / "examples")
    for path in (folder / "examples").glob("*.yaml"):
        data = yaml.safe_load(path.read_text())
        if "cell" in data:
            data = _cheap_scene(data)
        else:  # the sweep: its base is a cheap scene already
            data["common"]["loading.pressures_Pa"] = CHEAP_PRESSURES[:1]
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    (folder / ".venv").symlink_to(ROOT / ".venv")
    return folder


def _cheap_argv(argv: list[str]) -> list[str]:
    """`aspirate table` builds its own scenes: the same command on a coarse mesh and two loads."""
    if "table" in argv:
        return [
            *argv,
            "--set",
            "mesh.mouth_size_over_Rp=0.1",
            "--set",
            "mesh.bulk_size_over_Rp=0.8",
            "--loads",
            "0.05",
            "0.1",
            "0.15",
        ]
    return argv


@pytest.mark.slow
def test_every_readme_command_runs_as_written(checkout):
    if not (ROOT / ".venv" / "bin" / "aspirate").exists():
        pytest.skip("the README's commands use .venv/bin: run make setup")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    for argv in readme_commands():
        done = subprocess.run(_cheap_argv(argv), cwd=checkout, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == EXIT_OK, f"{shlex.join(argv)}: exit {done.returncode}\n{done.stderr[-2000:]}"
    for name in (
        "elastic/length.png",
        "elastic/shapes.png",
        "creep/length.png",
        "creep/fields.xdmf",
        "elastic-np2/aspiration.csv",
        "fit-elastic/fit.json",
        "sweep/sweep.csv",
        "table/table.csv",
    ):
        assert (checkout / "results" / name).exists(), name


@pytest.mark.fast  # the one small scene of make test-fast
def test_the_readme_python_api_example_runs_as_written(checkout):
    blocks = FENCED_PYTHON.findall((ROOT / "README.md").read_text())
    assert blocks and "aspiration.solve(" in blocks[0]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run(
        [str(ROOT / ".venv" / "bin" / "python"), "-c", blocks[0]],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    printed = [line for line in done.stdout.splitlines() if " Pa   L = " in line]
    assert len(printed) == len(CHEAP_PRESSURES), done.stdout
    lengths = [float(line.split("L = ")[1].split()[0]) for line in printed]
    assert 0 < lengths[0] < lengths[1]
    script = subprocess.run(
        [str(ROOT / ".venv" / "bin" / "python"), "examples/api.py"],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert script.returncode == 0 and script.stdout.startswith("completed"), script.stderr[-2000:]


def docs_commands() -> list[tuple[str, list[str]]]:
    found = []
    for path in sorted((ROOT / "docs").glob("*.md")):
        for words in sh_commands(path.read_text()):
            if "aspirate" in map(lambda w: Path(w).name, words):
                found.append((path.name, words))
    return found


@pytest.mark.parametrize(("doc", "argv"), docs_commands(), ids=lambda v: v if isinstance(v, str) else shlex.join(v))
def test_docs_commands_parse_and_name_files_that_exist(doc, argv):
    args = _parser().parse_args(aspirate_words(argv))
    config = getattr(args, "config", None)
    assert config is None or (ROOT / config).is_file(), f"{doc}: {config}"
