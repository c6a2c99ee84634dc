"""Bad input of any kind: every command says what is wrong on stderr, one line per problem
prefixed `aspirate: error:`, and exits 2; never a traceback, a hang or a memory blow-up.

tests/data/hostile holds the files a repository can carry; what cannot be committed (a
directory, a symlink loop, a pipe, an unreadable file, a huge file, an unusable output
directory) is made here. Generated garbage (seeded byte mutations of the examples, and every
value of the examples replaced by values of the wrong kind) must not crash the parser either.
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import EXAMPLES, QUICK, write_scene

from aspiration.cli import EXIT_BAD_INPUT, main

HOSTILE = Path(__file__).resolve().parent / "data" / "hostile"
COMMANDS = (["check"], ["run"], ["sweep"], ["sweep", "--check"], ["fit"])
FAST_S = 5.0  # what "fails fast" means here: parse and refuse, nothing expanded

# file -> what its one line says
CORPUS = {
    "alias_bomb.yaml": "refused: stands for more than 100000 values once its aliases are expanded",
    "deep_sequence.yaml": "refused: nested deeper than 50 levels",
    "deep_mapping.yaml": "refused: nested deeper than 50 levels",
    "cyclic_alias.yaml": "refused: an alias refers to the node that holds it",
    "empty.yaml": "empty file",
    "comments_only.yaml": "empty file",
    "huge_integer.yaml": "a value cannot be read",
    "impossible_date.yaml": "a value cannot be read (month must be in 1..12)",
    "unhashable_key.yaml": "not valid YAML (found unhashable key)",
    "two_documents.yaml": "not valid YAML",
    "latin1.yaml": "not a text file (line 1 is not UTF-8)",
    "nul_bytes.yaml": "not a text file (it holds NUL bytes)",
    "binary.yaml": "not a text file (line 1 is not UTF-8)",
    "model_is_a_list.yaml": "",  # check, run, fit: material.model; sweep: this is a scene file
}


def run_cli(argv: list[str]) -> tuple[int, str, str, float]:
    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - start


def assert_one_error_line(code: int, out: str, err: str, expected: str = "") -> str:
    assert code == EXIT_BAD_INPUT, err
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("aspirate: error: "), err
    assert expected in lines[0], err
    return lines[0]


def test_every_corpus_file_has_an_expectation():
    assert {p.name for p in HOSTILE.iterdir()} == set(CORPUS)


@pytest.mark.parametrize("name", sorted(set(CORPUS) - {"alias_bomb.yaml"}))
@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_corpus_file_is_one_line_and_exit_2_fast(name, command):
    code, out, err, seconds = run_cli([*command, str(HOSTILE / name)])
    assert_one_error_line(code, out, err, CORPUS[name])
    assert seconds < FAST_S


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_alias_bomb_fails_fast(command):
    """In a process of its own, so that an expansion is a timeout here rather than a hang."""
    proc = subprocess.run(
        [sys.executable, "-m", "aspiration", *command, str(HOSTILE / "alias_bomb.yaml")],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert_one_error_line(proc.returncode, proc.stdout, proc.stderr, CORPUS["alias_bomb.yaml"])


def _unreadable(tmp_path: Path) -> Path:
    """A file this process cannot open: mode 000, or for root (who reads any mode) a kernel
    file that refuses even root."""
    path = tmp_path / "unreadable.yaml"
    path.write_text("cell: {}\n")
    path.chmod(0)
    for candidate in (path, Path("/proc/1/mem")):
        try:
            with candidate.open("rb") as f:
                f.read(1)
        except PermissionError:
            return candidate
        except OSError:
            continue
    pytest.skip("no file here that this process cannot read")


def _places(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Config paths that are not a readable file, and what their line says."""
    loop = tmp_path / "loop.yaml"
    loop.symlink_to(tmp_path / "loop2.yaml")
    (tmp_path / "loop2.yaml").symlink_to(loop)
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # opening it would block until a writer came
    sparse = tmp_path / "sparse.yaml"
    with sparse.open("wb") as f:
        f.truncate(8 << 30)  # 8 GiB on paper, none on disk: the size is refused before reading
    large = tmp_path / "large.yaml"
    large.write_text("# padding\n" * 200_000)
    return {
        "a directory": (EXAMPLES, "is a directory, not a file"),
        "a symlink loop": (loop, "cannot be read (Too many levels of symbolic links)"),
        "a missing file": (tmp_path / "missing.yaml", "no such file"),
        "a pipe": (fifo, "is not a regular file"),
        "an 8 GiB file": (sparse, "larger than 1048576 bytes"),
        "a 2 MB file": (large, "larger than 1048576 bytes"),
        "an unreadable file": (_unreadable(tmp_path), "cannot be read (Permission denied)"),
    }


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_a_config_that_is_no_readable_file_is_one_line(tmp_path, command):
    for what, (path, expected) in _places(tmp_path).items():
        code, out, err, seconds = run_cli([*command, str(path)])
        line = assert_one_error_line(code, out, err, expected)
        assert str(path) in line, what
        assert seconds < FAST_S, what


def test_fit_data_that_is_no_readable_file_is_one_line(tmp_path):
    config = yaml.safe_load((EXAMPLES / "fit-elastic.yaml").read_text())
    for what, (path, expected) in _places(tmp_path).items():
        config["fit"]["data"] = str(path)
        config_path = tmp_path / "fit.yaml"
        config_path.write_text(yaml.safe_dump(config))
        code, out, err, _ = run_cli(["fit", str(config_path), "--out", str(tmp_path / "fit")])
        # a measured curve may be larger than a scene (64 MiB): the 2 MB of comments is an empty curve
        expected = "empty file" if what == "a 2 MB file" else expected.removesuffix(" 1048576 bytes")
        assert_one_error_line(code, out, err, expected)
    assert not (tmp_path / "fit").exists()


# -- output directories that cannot be used -------------------------------------------------------


def _unwritable_parent(tmp_path: Path) -> Path:
    """A directory nothing can be created in: mode 500, or for root a sysfs directory."""
    parent = tmp_path / "read-only"
    parent.mkdir()
    parent.chmod(0o500)
    for candidate in (parent, Path("/sys")):
        try:
            (candidate / "aspiration-probe").mkdir()
        except OSError:
            return candidate
        (candidate / "aspiration-probe").rmdir()
    pytest.skip("no read-only place here")


@pytest.fixture
def coarse_scene(tmp_path) -> Path:
    return write_scene(tmp_path / "scene.yaml", **QUICK)


def _unusable_outputs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    standing = tmp_path / "a-file"
    standing.write_text("not a directory\n")
    return {
        "a file stands there": (standing, "a file stands there"),
        "a file on the way": (standing / "results", "a file stands there"),
        "read-only": (_unwritable_parent(tmp_path) / "results", "cannot create the output directory"),
    }


@pytest.mark.parametrize("command", [["run"], ["sweep"], ["fit"]], ids=" ".join)
def test_an_output_directory_that_cannot_be_created_is_one_line(tmp_path, coarse_scene, command):
    config = {"run": coarse_scene, "sweep": EXAMPLES / "sweep.yaml", "fit": EXAMPLES / "fit-elastic.yaml"}
    for what, (out, expected) in _unusable_outputs(tmp_path).items():
        code, stdout, err, seconds = run_cli(["-q", *command, str(config[command[0]]), "--out", str(out)])
        assert_one_error_line(code, stdout, err, expected)
        assert seconds < FAST_S, what  # refused before any mesh or solve


# -- results directories that aspirate plot cannot read ------------------------------------------

HEADER = "step,time_s,pressure_Pa,length_um,length_over_Rp,requested\n"
GOOD_ROW = "0,,10,0,0,1\n"


def _bad_results(tmp_path: Path) -> dict[str, tuple[dict[str, bytes | None], str]]:
    """Results directories (file name -> content, None for a directory) and their line."""
    text = lambda s: s.encode()  # noqa: E731
    return {
        "binary csv": ({"aspiration.csv": (HOSTILE / "binary.yaml").read_bytes()}, "not a text file"),
        "csv with NUL": ({"aspiration.csv": text(HEADER + "0,\0,1,1,1,1\n")}, "not a text file"),
        "csv without the columns": ({"aspiration.csv": text("a,b\n1,2\n")}, "not an aspiration.csv (no column"),
        "csv with text for a number": ({"aspiration.csv": text(HEADER + "0,,ten,0,0,1\n")}, "not an aspiration.csv"),
        "csv with a short row": ({"aspiration.csv": text(HEADER + "0,,10\n")}, "not an aspiration.csv"),
        "csv is a directory": ({"aspiration.csv": None}, "is a directory"),
        "summary not JSON": ({"aspiration.csv": text(HEADER + GOOD_ROW), "summary.json": text("{")}, "not JSON"),
        "summary a list": (
            {"aspiration.csv": text(HEADER + GOOD_ROW), "summary.json": text("[1]")},
            "not a summary.json",
        ),
        "summary with bad inputs": (
            {
                "aspiration.csv": text(HEADER + GOOD_ROW),
                "summary.json": text('{"inputs": {"cell": 3}, "scales": {"Rp_um": 2.5}}'),
            },
            "inputs are not a valid scene",
        ),
    }


def test_a_results_directory_plot_cannot_read_is_one_line(tmp_path):
    standing = tmp_path / "a-file"
    standing.write_text("x\n")
    code, out, err, _ = run_cli(["plot", str(standing)])
    assert_one_error_line(code, out, err, "is a file, not a results directory")
    for what, (files, expected) in _bad_results(tmp_path).items():
        directory = tmp_path / what.replace(" ", "-")
        directory.mkdir()
        for name, content in files.items():
            (directory / name).mkdir() if content is None else (directory / name).write_bytes(content)
        code, out, err, _ = run_cli(["plot", str(directory)])
        assert_one_error_line(code, out, err, expected)
        assert not (directory / "length.png").exists(), what


# -- generated garbage ----------------------------------------------------------------------------

YAML_PIECES = [
    b"{",
    b"}",
    b"[",
    b"]",
    b": ",
    b"- ",
    b"&a ",
    b"*a",
    b"!!binary ",
    b"!!int ",
    b"\n  ",
    b"? ",
    b"'",
    b'"',
    b"#",
    b",",
    b"null",
    b"~",
    b"1e400",
    b".nan",
    b"[1, 2]",
    b"{}",
    b"\t",
    b"%YAML 1.1\n",
]
EXAMPLE_FILES = ("elastic.yaml", "creep.yaml", "biphasic.yaml", "sweep.yaml", "fit-elastic.yaml", "fit-creep.yaml")


def _mutated(rng: np.random.Generator, text: bytes) -> bytes:
    """A few random edits: a byte changed, a YAML token put in, a span cut or copied, a truncation."""
    data = bytearray(text)
    for _ in range(rng.integers(1, 6)):
        i = int(rng.integers(0, len(data) + 1))
        kind = rng.integers(0, 5)
        if kind == 0 and data:
            data[min(i, len(data) - 1)] = int(rng.integers(0, 256))
        elif kind == 1:
            data[i:i] = YAML_PIECES[rng.integers(0, len(YAML_PIECES))]
        elif kind == 2:
            del data[i : i + int(rng.integers(1, 20))]
        elif kind == 3:
            del data[i:]
        else:
            j = int(rng.integers(0, len(data) + 1))
            data[i:i] = data[j : j + int(rng.integers(1, 40))]
    return bytes(data)


def _assert_handled(argv: list[str], what: str) -> None:
    try:
        code, _, err, _ = run_cli(argv)
    except BaseException as exc:
        pytest.fail(f"{what}: {' '.join(argv[:-1])} raised {type(exc).__name__}: {exc}")
    assert code in (0, EXIT_BAD_INPUT), f"{what}: exit {code}: {err}"
    assert all(line.startswith("aspirate: error: ") for line in err.splitlines()), f"{what}: {err}"


def test_seeded_garbage_never_escapes_as_a_traceback(tmp_path):
    rng = np.random.default_rng(20260614)
    examples = [(EXAMPLES / name).read_bytes() for name in EXAMPLE_FILES]
    path = tmp_path / "garbage.yaml"
    (tmp_path / "data").mkdir()  # a fit config's data path resolves somewhere
    for n in range(400):
        if n % 4 == 0:
            data = rng.integers(0, 256, int(rng.integers(0, 400)), dtype=np.uint8).tobytes()
        else:
            data = _mutated(rng, examples[rng.integers(0, len(examples))])
        path.write_bytes(data)
        for command in (["check"], ["sweep", "--check"]):
            _assert_handled([*command, str(path)], f"case {n} ({data[:80]!r})")


WRONG_KINDS = [[1], {"a": 1}, None, "x", -1, float("inf"), True, [[1]], {"model": [1]}, [{"a": 1}]]


def _value_paths(data, prefix=()):
    """Every key path of a parsed YAML document, sections and lists included."""
    yield prefix
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        yield from _value_paths(value, (*prefix, key))


@pytest.mark.parametrize("name", ["elastic.yaml", "fit-elastic.yaml", "fit-creep.yaml", "sweep.yaml"])
def test_every_value_of_the_wrong_kind_is_a_clean_error(tmp_path, name):
    base = yaml.safe_load((EXAMPLES / name).read_text())
    path = tmp_path / name
    for where in _value_paths(base):
        for wrong in WRONG_KINDS:
            data = copy.deepcopy(base)
            if where:
                target = data
                for key in where[:-1]:
                    target = target[key]
                target[where[-1]] = copy.deepcopy(wrong)
            else:
                data = wrong
            path.write_text(yaml.safe_dump(data))
            for command in (["check"], ["sweep", "--check"]):
                _assert_handled([*command, str(path)], f"{'.'.join(map(str, where))} = {wrong!r}")
