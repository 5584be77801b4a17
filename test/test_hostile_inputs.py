"""Hostile vehicle files and command-line values: each is a one-line refusal (exit 2), never a
hang, a memory blow-up, a traceback or a late failure.

The corpus is test/corpus/vehicles/*.yaml, one attack per file; its first lines say what it
attacks (``# Attacks:``), the fragments the one-line message must hold, the field or the file it
names among them (``# Expect: a | b``), and, for the few rules only ``launchdiv validate``
applies at load (the graph's rules: stream size, modes, meshes), ``# Refused by: validate``.
Cases that cannot be data (a FIFO, /dev/zero, a symlink loop, NUL bytes, invalid UTF-8, a file
past the size limit) are built here.
"""

from __future__ import annotations

import copy
import math
import os
import random
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from launchdiv_ros.cli import main
from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import SHOWN_CHARS, ConfigError
from launchdiv_ros.core.io.yaml_vehicle import parse_yaml_text, vehicle_from_mapping

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "test" / "data" / "legacy_sample_vehicle.yaml"
CORPUS = ROOT / "test" / "corpus" / "vehicles"
FILES = sorted(CORPUS.glob("*.yaml"))
# CPU seconds one refusal may take (the alias bomb included); the machine is shared, so the
# CPU time of the thread that refuses is measured, not the wall clock, nor the process's (which
# counts the threads earlier tests of this process leave running: executors, servers, clients).
MAX_SECONDS = 1.0
# A file that is large but well formed is read whole before its list is counted: the pure-Python
# YAML parser takes about 8 µs of CPU a byte (the 62 kB list of 10,001 λ values: 0.5 s on an idle
# machine, twice that when the cores are shared), so its refusal may take this much more a byte.
SECONDS_PER_BYTE = 25e-6


def budget(path: Path) -> float:
    """CPU seconds the refusal of the file at ``path`` may take (a path that is no regular
    file is refused before anything is read)."""
    try:
        size = path.stat().st_size if path.is_file() else 0
    except OSError:  # a symlink loop, say
        size = 0
    return MAX_SECONDS + SECONDS_PER_BYTE * size


def header(path: Path) -> dict[str, str]:
    """The ``# Key: value`` lines at the top of a corpus file."""
    fields = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("# ") or ":" not in line:
            break
        key, _, value = line[2:].partition(":")
        fields[key.strip()] = value.strip()
    return fields


def expected(path: Path) -> list[str]:
    return [part.strip() for part in header(path)["Expect"].split("|")]


def validate_only(path: Path) -> bool:
    return header(path).get("Refused by", "").startswith("validate")


@pytest.fixture(scope="module", autouse=True)
def warm() -> None:
    # Imports and the first mesh are paid once, not by the first timed case.
    assert main(["validate", str(SAMPLE), "--json"]) == 0


def refuse(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[str, float]:
    """Run ``launchdiv argv`` in this process: exit 2, exactly one non-empty stderr line that
    starts with ``launchdiv: ``, no traceback, nothing on stdout. The line and the CPU time."""
    capsys.readouterr()
    start = time.thread_time()
    code = main(argv)
    spent = time.thread_time() - start
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert code == 2, captured.err[:2000]
    assert len(lines) == 1, captured.err[:2000]
    assert lines[0].startswith("launchdiv: "), lines[0]
    assert "Traceback" not in captured.err
    assert captured.out == ""
    return lines[0], spent


# --- the corpus ------------------------------------------------------------------------------


def test_corpus_is_large_and_every_file_says_what_it_attacks() -> None:
    assert len(FILES) >= 60
    for path in FILES:
        fields = header(path)
        assert fields.get("Attacks") and fields.get("Expect"), path.name


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_validate_refuses_each_corpus_file_on_one_line(capsys: pytest.CaptureFixture[str],
                                                       path: Path) -> None:
    line, spent = refuse(capsys, ["validate", str(path)])
    for fragment in expected(path):
        assert fragment in line, line
    assert len(line) < 600, line
    assert spent < budget(path), f"{spent:.2f} s"
    if path.name.startswith("alias"):  # an alias bomb is refused as it expands: in under 1 s
        assert spent < MAX_SECONDS, f"{spent:.2f} s"


LOADED = [p for p in FILES if not validate_only(p)]
# Every subcommand that reads a vehicle file, with every output it can write: a refusal at load
# leaves none of them, not even half-written.
COMMANDS = {
    "validate": ["--json"],
    "modes": ["--json", "--plot", "{out}/modes.png"],
    "aero": ["--resolution", "coarse", "--json", "--plot", "{out}/aero.png",
             "--panels-json", "{out}/panels.json"],
    "respond": ["--lambda", "1000", "--resolution", "coarse", "--json", "--plot",
                "{out}/respond.png"],
    "divergence": ["--resolution", "coarse", "--json", "--plot", "{out}/divergence.png"],
    "envelope": ["--trajectory", str(ROOT / "config" / "sample_trajectory.csv"), "--resolution",
                 "coarse", "--json", "--plot", "{out}/envelope.png"],
    "trajectory": ["--motor", str(ROOT / "config" / "sample_motor.eng"), "-o",
                   "{out}/flight.csv"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_subcommand_refuses_every_hostile_file_writing_nothing(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, command: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    options = [a.format(out=out) for a in COMMANDS[command]]
    for path in LOADED:
        line, _ = refuse(capsys, [command, str(path), *options])
        assert all(fragment in line for fragment in expected(path)), (path.name, line)
    for path in built_cases(tmp_path):
        refuse(capsys, [command, str(path), *options])
    assert list(out.iterdir()) == []


# --- cases built in code ---------------------------------------------------------------------


def built_cases(folder: Path) -> list[Path]:
    """Files that cannot be committed as data, each refused when the file is read."""
    folder = folder / "built"
    folder.mkdir(exist_ok=True)
    made = []
    for name, make in BUILDERS.items():
        path = folder / name
        if not os.path.lexists(path):
            make(path)
        made.append(path)
    return made


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _loop(path: Path) -> None:
    other = path.with_name(path.name + "_other")
    os.symlink(other, path)
    os.symlink(path, other)


def _oversized(path: Path) -> None:
    with path.open("wb") as f:  # sparse: 2 MiB of size, no disk
        f.truncate(2 * limits.MAX_VEHICLE_FILE_BYTES)


def _nul_bytes(path: Path) -> None:
    path.write_bytes(SAMPLE.read_bytes().replace(b"name: sample", b"name: sa\x00mple"))


def _invalid_utf8(path: Path) -> None:
    path.write_bytes(SAMPLE.read_bytes().replace(b"tangent_ogive", b"tangent_\xff\xfeogive"))


def _huge_array(path: Path) -> None:
    # 300,000 values in 600 kB: under the size limit, far past the node budget.
    text = SAMPLE.read_text().replace("x:              [0.184,", "x: [" + "0," * 300_000 + "0.184,")
    path.write_text(text)


def _socket(path: Path) -> None:
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.close()  # the socket file stays


def _dev_zero(path: Path) -> None:
    os.symlink("/dev/zero", path)


BUILDERS: dict[str, Callable[[Path], None]] = {
    "fifo.yaml": _fifo, "symlink_loop.yaml": _loop, "oversized.yaml": _oversized,
    "nul_bytes.yaml": _nul_bytes, "invalid_utf8.yaml": _invalid_utf8,
    "huge_array.yaml": _huge_array, "socket.yaml": _socket, "dev_zero.yaml": _dev_zero,
    "directory.yaml": lambda p: p.mkdir(),
}
# What the line must say of each (the file is named in every one of them).
BUILT_RULES = {
    "fifo.yaml": "is a FIFO", "symlink_loop.yaml": "loop of symbolic links",
    "oversized.yaml": f"at most {limits.MAX_VEHICLE_FILE_BYTES} bytes",
    "nul_bytes.yaml": "not valid YAML", "invalid_utf8.yaml": "not UTF-8",
    "huge_array.yaml": "expands to more than", "socket.yaml": "socket",
    "dev_zero.yaml": "character device", "directory.yaml": "is a directory",
}


@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_validate_refuses_files_built_in_code(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path, name: str) -> None:
    path = next(p for p in built_cases(tmp_path) if p.name == name)
    line, spent = refuse(capsys, ["validate", str(path)])
    assert BUILT_RULES[name] in line, line
    assert name in line or "structure.stations.x" in line, line
    assert spent < budget(path), f"{spent:.2f} s"


@pytest.mark.parametrize("path", ["/dev/zero", "", "no\nsuch\nfile.yaml", "nul\0in.yaml",
                                  "x" * 5000, "/etc/passwd/child.yaml"],
                         ids=["dev-zero", "empty", "newlines", "nul", "too-long", "not-dir"])
def test_validate_refuses_hostile_paths(capsys: pytest.CaptureFixture[str], path: str) -> None:
    line, spent = refuse(capsys, ["validate", path])
    assert "input error" in line and len(line) < 400, line
    assert spent < MAX_SECONDS


@pytest.mark.parametrize("name", ["fifo.yaml", "dev_zero.yaml"])
def test_fifo_and_dev_zero_in_a_real_process(tmp_path: Path, name: str) -> None:
    # A FIFO with no writer blocks a plain open(); /dev/zero never ends: a hang would be
    # killed by the timeout and fail the test.
    path = next(p for p in built_cases(tmp_path) if p.name == name)
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "launchdiv_ros.cli", "validate", str(path)],
                            capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith("launchdiv: "), result.stderr
    assert name in lines[0] and "Traceback" not in result.stderr
    assert time.monotonic() - start < 30


# --- the model, called from Python -----------------------------------------------------------


def sample_data() -> dict:
    return parse_yaml_text(SAMPLE.read_text())  # type: ignore[return-value]


def test_values_too_large_for_a_float_are_refused_by_the_model() -> None:
    data = sample_data()
    data["structure"]["flexural_rigidity"][0] = 10**400
    with pytest.raises(ConfigError, match=r"flexural_rigidity\[0\] = <integer of about 401 "
                                          r"digits>: is too large for a float"):
        vehicle_from_mapping(data)
    data = sample_data()
    data["analysis"]["lambda_sweep"] = {"start": 10**5000, "stop": 1, "step": 1}
    with pytest.raises(ConfigError, match="5001 digits"):
        vehicle_from_mapping(data)


def test_million_element_lists_are_refused_before_conversion() -> None:
    data = sample_data()
    data["analysis"]["lambda_sweep"] = [object()] * 1_000_000  # converting one would fail
    start = time.thread_time()
    with pytest.raises(ConfigError, match=r"analysis.lambda_sweep = <list of 1000000>"):
        vehicle_from_mapping(data)
    data = sample_data()
    data["geometry"]["sections"] = [object()] * 1_000_000
    with pytest.raises(ConfigError, match=r"geometry.sections = <list of 1000000>"):
        vehicle_from_mapping(data)
    assert time.thread_time() - start < MAX_SECONDS


def test_a_message_never_shows_a_huge_value() -> None:
    shared: list = [1.0]
    for _ in range(30):  # 10³⁰ elements if expanded, a few objects in memory
        shared = [shared] * 10
    start = time.thread_time()
    err = ConfigError("structure.stations.mass", shared, "must be a list of numbers")
    assert time.thread_time() - start < 0.1
    assert len(str(err)) < 2 * SHOWN_CHARS + 40
    assert len(str(ConfigError("name", "x" * 10**6, "rule"))) < 2 * SHOWN_CHARS


# --- command-line values ---------------------------------------------------------------------

S = str(SAMPLE)
OPTION_CASES = {
    "lambda-list-10001": (["divergence", S, "--lambda", ",".join(["1000"] * 10_001)],
                          "--lambda", "at most 10000"),
    "lambda-range-inf-count": (["divergence", S, "--lambda-range", "1:1e308:1e-300"],
                               "--lambda-range", "must be <= 10000"),
    "lambda-range-billion": (["divergence", S, "--lambda-range", "1:1e9:0.5"], "--lambda-range",
                             "must be <= 10000"),
    "lambda-inf": (["divergence", S, "--lambda", "1e999"], "--lambda", "must be finite"),
    "lambda-repeated": (["divergence", S, "--lambda", "9000,9000"], "--lambda",
                        "must not repeat"),
    "lambda-above-ceiling": (["divergence", S, "--lambda", "2e9"], "--lambda",
                             "must be in [1e-06, 1e+09] N"),
    "divergence-resolution": (["divergence", S, "--resolution", "ultra"], "--resolution",
                              "invalid choice"),
    "respond-lambda-1e300": (["respond", S, "--lambda", "1e300"], "--lambda", "≤ 1e+09 N"),
    "respond-lambda-nan": (["respond", S, "--lambda", "nan"], "--lambda", "must be finite"),
    "respond-lambda-10k-chars": (["respond", S, "--lambda", "x" * 10_000], "--lambda",
                                 "must be a number"),
    "respond-alpha-inf": (["respond", S, "--lambda", "9000", "--alpha-deg", "1e999"],
                          "--alpha-deg", "finite"),
    "respond-resolution": (["respond", S, "--lambda", "9000", "--resolution", "ultra"],
                           "--resolution", "invalid choice"),
    "modes-count-5000-digits": (["modes", S, "--count", "9" * 5000], "--count",
                                "must be an integer"),
    "modes-count-negative": (["modes", S, "--count", "-3"], "--count = -3", "between 2"),
    "modes-plot-nul": (["modes", S, "--plot", "x\0.png"], "--plot", "NUL"),
    "aero-alpha-nan": (["aero", S, "--alpha-deg", "nan"], "--alpha-deg", "finite"),
    "aero-mach-inf": (["aero", S, "--mach", "inf"], "--mach", "finite"),
    "validate-path-5000-chars": (["validate", "x" * 5000], "input error", "too long"),
}


@pytest.mark.parametrize("case", sorted(OPTION_CASES))
def test_hostile_option_is_one_short_line(capsys: pytest.CaptureFixture[str], case: str) -> None:
    argv, field, rule = OPTION_CASES[case]
    line, spent = refuse(capsys, argv)
    assert field in line and rule in line, line
    assert len(line) < 600, line
    assert spent < MAX_SECONDS


def test_hostile_cases_number_at_least_forty() -> None:
    assert len(FILES) + len(BUILDERS) + len(OPTION_CASES) >= 40


# --- seeded mutations of the sample ----------------------------------------------------------

HOSTILE_VALUES: list[object] = [
    1e308, -1e308, 1e-308, 5e-324, 0, -1, -0.0, 10**200, 10**400, 2**53 + 1, math.nan, math.inf,
    -math.inf, "nan", "1e5", "", "x" * 300, "ünïcödé", "\x00", "a/b", True, False, None, [],
    {}, [[1.0, [2.0]]], {"a": 1}, [1.0] * 3000, [0.5, 0.25], 1.5, 3, 1e9, 1e-9,
]


def _leaves(value: object, path: tuple = ()) -> list[tuple]:
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _leaves(v, (*path, k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _leaves(v, (*path, i))] + [path]
    return [path]


def _replace(data: dict, path: tuple, value: object) -> None:
    """Set the leaf at ``path`` (a no-op when an earlier mutation removed it)."""
    target: object = data
    try:
        for key in path[:-1]:
            target = target[key]  # type: ignore[index]
        target[path[-1]] = value  # type: ignore[index]
    except (KeyError, IndexError, TypeError):
        pass


def test_random_mutations_never_give_a_traceback(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    rng = random.Random(20240601)
    base = sample_data()
    leaves = [p for p in _leaves(base) if p]
    target = tmp_path / "mutant.yaml"
    start = time.monotonic()
    outcomes = {0: 0, 2: 0}
    for _ in range(300):
        data = copy.deepcopy(base)
        for _ in range(rng.choice((1, 1, 1, 2))):
            _replace(data, rng.choice(leaves), copy.deepcopy(rng.choice(HOSTILE_VALUES)))
        target.write_text(yaml.safe_dump(data, allow_unicode=True))
        capsys.readouterr()
        code = main(["validate", str(target)])
        captured = capsys.readouterr()
        assert "Traceback" not in captured.err
        lines = [line for line in captured.err.splitlines() if line.strip()]
        assert code in (0, 2), (code, captured.err)
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith("launchdiv: "), captured.err
        outcomes[code] += 1
    assert outcomes[2] > 150  # the mutations are mostly hostile
    assert time.monotonic() - start < 60
