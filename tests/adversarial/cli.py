"""Command-line cases: every subcommand of the ``quadcart`` program.

Each case runs the binary (``QUADCART_BIN``, default the release build) in a
forked child of the harness, which has already set ``RLIMIT_AS``, so the
program inherits the memory limit; ``subprocess`` enforces the time limit.
Expected: exit 0 on success; exit 2 with one non-empty stderr line naming
the file, flag or field for bad input; 130 after SIGINT/SIGTERM/SIGHUP, with
the MCAP log written so far finished (it reads with a seeking reader and has
a summary). Never a panic (``panicked at``), never a death by signal.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from functools import partial
from collections.abc import Iterator, Sequence
from pathlib import Path

from .files import Files
from .harness import Case, CliRun
from .paths import REFERENCE, REPO

BIN = Path(os.environ.get("QUADCART_BIN", str(REPO / "target" / "release" / "quadcart")))
RUN_LIMIT = 20.0
"""Seconds one run of the program may take."""


def available() -> bool:
    return BIN.is_file() and os.access(BIN, os.X_OK)


def _run(args: Sequence[str | Path], codes: tuple[int, ...], cwd: Path) -> CliRun:
    try:
        done = subprocess.run([str(BIN), *map(str, args)], cwd=cwd, capture_output=True, text=True,
                              timeout=RUN_LIMIT, stdin=subprocess.DEVNULL, errors="replace")
    except subprocess.TimeoutExpired:
        return CliRun(-999, f"timed out after {RUN_LIMIT} s", codes)
    return CliRun(done.returncode, done.stderr, codes)


def log_is_finished(path: Path) -> tuple[bool, str]:
    """Whether ``path`` is a finished MCAP: a seeking reader finds its summary."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is None:
                return False, "no summary section"
            count = sum(1 for _ in reader.iter_messages())
    except Exception as err:  # noqa: BLE001 - any failure to read means unfinished
        return False, f"{type(err).__name__}: {err}"
    return True, f"{count} messages"


def _interrupted(sig: signal.Signals, cwd: Path, delay: float = 1.0) -> CliRun:
    """``simulate --duration 3600`` sent ``sig`` after ``delay`` s: 130 and a finished log."""
    out = cwd / f"interrupted-{sig.name}.mcap"
    process = subprocess.Popen([str(BIN), "simulate", "--duration", "3600", "--out", str(out)], cwd=cwd,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    process.send_signal(sig)
    try:
        _, stderr = process.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        process.kill()
        _, stderr = process.communicate()
        return CliRun(-999, f"still running 10 s after {sig.name}", (130,))
    finished, note = log_is_finished(out) if out.exists() else (False, "no log written")
    return CliRun(process.returncode, stderr, (130,), finished, note)


def _case(name: str, args: Sequence[str | Path], codes: tuple[int, ...], names: Sequence[str], cwd: Path) -> Case:
    return Case(f"cli/{name}", "cli", lambda: _run(args, codes, cwd), "cli", names=tuple(names),
                timeout=RUN_LIMIT + 5)


BAD_NUMBERS = ("nan", "NaN", "inf", "-inf", "-1", "0", "1e300", "-1e300", "1e-300", "abc", "", "0x10", "1_000")


def _number_cases(cwd: Path) -> Iterator[Case]:
    for value in BAD_NUMBERS:
        codes = (0, 2) if value in ("1e-300",) else (2,)
        yield _case(f"simulate --duration {value!r}", ["simulate", "--duration", value, "--out", cwd / "d.mcap"],
                    codes, ["--duration", "duration"], cwd)
        yield _case(f"simulate --duration={value}", ["simulate", f"--duration={value}", "--out", cwd / "d.mcap"],
                    codes, ["--duration", "duration"], cwd)
    for value in ("-1", "1.5", "abc", "nan", "99999999999999999999999", ""):
        yield _case(f"simulate --seed {value!r}", ["simulate", "--duration", "0.5", "--seed", value, "--out",
                                                   cwd / "s.mcap"], (2,), ["--seed", "seed"], cwd)


def _file_cases(files: Files, cwd: Path, mcap: Path, scenario: Path) -> Iterator[Case]:
    logs = {**files.damaged("cli-log", mcap.read_bytes(), "mcap"), **files.foreign("cli.mcap")}
    for label, path in logs.items():
        codes = (0, 2) if label.startswith(("flipped", "truncated")) else (2,)
        names = [path.name, str(path)]
        # inspect is a general MCAP tool: another program's MCAP may be listed.
        inspect_codes = (0, 2) if label.startswith("mcap_") else codes
        yield _case(f"inspect {label}", ["inspect", path], inspect_codes, names, cwd)
        yield _case(f"identify {label}", ["identify", path], codes, names, cwd)
    ulogs = {**files.damaged("cli-ulog", (REFERENCE / "px4_real_quad.ulg").read_bytes(), "ulg"),
             **files.foreign("cli.ulg")}
    for label, path in ulogs.items():
        codes = (0, 2) if label.startswith(("flipped", "truncated")) else (2,)
        yield _case(f"identify ulg {label}", ["identify", path], codes, [path.name, str(path)], cwd)
    scenarios = {**files.damaged("cli-scenario", scenario.read_bytes(), "toml"), **files.foreign("cli.toml")}
    for label, path in scenarios.items():
        # A TOML file cut at a line end, or with a flipped value, may still be a valid scenario.
        codes = (0, 2) if label.startswith(("flipped", "truncated")) or label == "empty" else (2,)
        for command in ("plan", "simulate"):
            extra: list[str | Path] = ["--duration", "0.5", "--out", cwd / "f.mcap"] if command == "simulate" else []
            yield _case(f"{command} {label}", [command, path, *extra], codes, [path.name, str(path)], cwd)
        yield _case(f"identify --vehicle {label}", ["identify", "--vehicle", path, str(REFERENCE / "px4_real_quad.ulg")],
                    codes, [path.name, str(path)], cwd)


def _out_cases(cwd: Path, mcap: Path, scenario: Path) -> Iterator[Case]:
    outs = {"proc": "/proc/adversarial.mcap", "directory": str(cwd), "missing_dir": "/nonexistent/dir/x.mcap",
            "empty": ""}
    for label, out in outs.items():
        names = [out, "--out"] if out else ["--out", "out"]
        yield _case(f"simulate --out {label}", ["simulate", "--duration", "0.5", "--out", out], (2,), names, cwd)
        yield _case(f"plan --out {label}", ["plan", scenario, "--out", out], (2,), names, cwd)
        yield _case(f"scenario --out {label}", ["scenario", "--out", out], (2,), names, cwd)
    copy = cwd / "same.toml"
    copy.write_bytes(scenario.read_bytes())
    yield _case("simulate --out = scenario", ["simulate", copy, "--duration", "0.5", "--out", copy], (2,),
                [copy.name, "--out"], cwd)
    yield _case("plan --out = scenario", ["plan", copy, "--out", copy], (2,), [copy.name, "--out"], cwd)


def _plain_cases(cwd: Path, mcap: Path, scenario: Path) -> Iterator[Case]:
    usage = ["command", "quadcart", "argument", "--help"]
    yield _case("no arguments", [], (2,), usage, cwd)
    yield _case("--help", ["--help"], (0,), [], cwd)
    yield _case("--version", ["--version"], (0,), [], cwd)
    yield _case("help", ["help"], (0,), [], cwd)
    yield _case("unknown subcommand", ["bogus"], (2,), ["bogus"], cwd)
    for command in ("simulate", "scenario", "plan", "inspect", "identify"):
        yield _case(f"{command} --help", [command, "--help"], (0,), [], cwd)
        yield _case(f"{command} --bogus", [command, "--bogus"], (2,), ["--bogus"], cwd)
        yield _case(f"help {command}", ["help", command], (0,), [], cwd)
    for command in ("plan", "inspect", "identify"):
        yield _case(f"{command} (no file)", [command], (2,), ["<", "required", "FILE", "SCENARIO"], cwd)
        yield _case(f"{command} two files", [command, mcap, mcap], (2,), [str(mcap), "unexpected", "argument"], cwd)
    yield _case("simulate (default)", ["simulate", "--duration", "0.5", "--out", cwd / "default.mcap"], (0,), [], cwd)
    yield _case("simulate --json", ["simulate", "--duration", "0.5", "--json", "--out", cwd / "j.mcap"], (0,), [], cwd)
    yield _case("scenario", ["scenario"], (0,), [], cwd)
    yield _case("plan scenario", ["plan", scenario], (0,), [], cwd)
    yield _case("inspect log", ["inspect", mcap], (0,), [], cwd)
    yield _case("identify log", ["identify", mcap], (0,), [], cwd)
    yield _case("identify ulg", ["identify", str(REFERENCE / "px4_real_quad.ulg")], (0,), [], cwd)
    yield _case("identify --commands bogus", ["identify", "--commands", "bogus", mcap], (2,), ["--commands", "bogus"], cwd)
    yield _case("identify --json", ["identify", "--json", mcap], (0,), [], cwd)


def _campaign(path: Path, sweep: str) -> Path:
    """The default mission cut to 0.3 s with ``sweep`` (TOML) as its [sweep] section."""
    text = __import__("quadcart").Scenario.default().to_toml()
    path.write_text(f"duration = 0.3\n{text}\n{sweep}")
    return path


def _sweep_cases(files: Files, cwd: Path, scenario: Path) -> Iterator[Case]:
    """``quadcart sweep``: tiny campaigns (3 runs of 0.3 s), bad files, counts and tables."""
    good = _campaign(cwd / "campaign.toml", '[sweep]\nruns = 3\nseed = 7\n[sweep.perturb]\n'
                     '"controller.model_error.mass" = { uniform = [0.8, 1.2] }\n')
    csv = cwd / "sweep.csv"
    yield _case("sweep campaign", ["sweep", good, "--out", csv], (0,), [], cwd)
    yield _case("sweep --json", ["sweep", good, "--json", "--out", cwd / "j.csv"], (0,), [], cwd)
    yield _case("sweep --runs 2 --workers 1", ["sweep", good, "--runs", "2", "--workers", "1", "--out", csv], (0,), [],
                cwd)
    yield _case("sweep --workers 1024", ["sweep", good, "--workers", "1024", "--out", csv], (0,), [], cwd)
    yield _case("sweep (default --out)", ["sweep", good], (0,), [], cwd)
    failing = _campaign(cwd / "failing.toml", '[sweep]\nruns = 4\nseed = 3\n[sweep.perturb]\n'
                        '"controller.model_error.mass" = { uniform = [-1.0, 1.5] }\n')
    yield _case("sweep draws that invalidate runs", ["sweep", failing, "--out", csv], (0,), [], cwd)
    yield _case("sweep --help", ["sweep", "--help"], (0,), [], cwd)
    yield _case("help sweep", ["help", "sweep"], (0,), [], cwd)
    yield _case("sweep --bogus", ["sweep", good, "--bogus"], (2,), ["--bogus"], cwd)
    yield _case("sweep (no file)", ["sweep"], (2,), ["<CAMPAIGN>", "required"], cwd)
    yield _case("sweep two files", ["sweep", good, good], (2,), [str(good), "unexpected"], cwd)
    yield _case("sweep no [sweep]", ["sweep", scenario, "--out", csv], (2,), ["`sweep`", "[sweep]"], cwd)
    bad_sections = {
        "unknown path": ('"controler.model_error.mass" = { uniform = [0.8, 1.2] }', "controler.model_error.mass"),
        "string field": ('"name" = { uniform = [0.0, 1.0] }', '"name"'),
        "low above high": ('"controller.model_error.mass" = { uniform = [1.2, 0.8] }', "controller.model_error.mass"),
        "huge low above high": ('"controller.model_error.mass" = { uniform = [1e300, 1.2] }',
                                "controller.model_error.mass"),
        "nan parameter": ('"controller.model_error.mass" = { normal = [nan, 0.1] }', "controller.model_error.mass"),
        "inf parameter": ('"controller.model_error.mass" = { uniform = [0.8, inf] }', "controller.model_error.mass"),
        "negative std": ('"controller.model_error.mass" = { normal = [1.0, -0.1] }', "controller.model_error.mass"),
        "empty choice": ('"controller.model_error.mass" = { choice = [] }', "controller.model_error.mass"),
        "unknown kind": ('"controller.model_error.mass" = { gaussian = [1.0, 0.1] }', "gaussian"),
        "wrong length": ('"controller.model_error.centre_of_mass" = { normal = [[0, 0], [1, 1]] }',
                         "controller.model_error.centre_of_mass"),
        "integer field": ('"trajectory.corridor_samples" = { uniform = [5, 10] }', "trajectory.corridor_samples"),
    }
    for label, (line, name) in bad_sections.items():
        path = _campaign(cwd / f"bad-{label.replace(' ', '-')}.toml", f"[sweep]\nruns = 3\n[sweep.perturb]\n{line}\n")
        yield _case(f"sweep {label}", ["sweep", path, "--out", cwd / "bad.csv"], (2,), [name], cwd)
    for label, section in {"runs 0": "[sweep]\nruns = 0\n", "runs negative": "[sweep]\nruns = -1\n",
                           "runs fraction": "[sweep]\nruns = 1.5\n", "no runs": "[sweep]\nseed = 1\n",
                           "seed negative": "[sweep]\nruns = 2\nseed = -1\n",
                           "unknown key": "[sweep]\nruns = 2\nbogus = 1\n"}.items():
        path = _campaign(cwd / f"section-{label.replace(' ', '-')}.toml", section)
        names = ["bogus"] if label == "unknown key" else ["seed"] if label.startswith("seed") else ["runs"]
        yield _case(f"sweep section {label}", ["sweep", path, "--out", cwd / "bad.csv"], (2,), names, cwd)
    for label, path in files.foreign("sweep.toml").items():
        yield _case(f"sweep {label}", ["sweep", path, "--out", cwd / "bad.csv"], (2,), [path.name, str(path)], cwd)
    for value in ("0", "-1", "1.5", "abc", "1e300", "100000001", "99999999999999999999999", "", "nan", "-0"):
        yield _case(f"sweep --runs {value!r}", ["sweep", good, "--runs", value, "--out", csv], (2,),
                    ["--runs", "runs"], cwd)
    for value in ("-1", "1.5", "1025", "abc", "", "1e300", "99999999999999999999999", "nan"):
        yield _case(f"sweep --workers {value!r}", ["sweep", good, "--workers", value, "--out", csv], (2,),
                    ["--workers", "workers"], cwd)
    outs = {"proc": "/proc/adversarial.csv", "directory": str(cwd), "missing_dir": "/nonexistent/dir/x.csv",
            "empty": ""}
    for label, out in outs.items():
        names = [out, "--out"] if out else ["--out", "out"]
        yield _case(f"sweep --out {label}", ["sweep", good, "--out", out], (2,), names, cwd)
    copy = _campaign(cwd / "same-campaign.toml", "[sweep]\nruns = 2\n")
    yield _case("sweep --out = scenario", ["sweep", copy, "--out", copy], (2,), [copy.name, "--out"], cwd)
    yield _case("sweep --out = ./scenario", ["sweep", copy, "--out", f"./{copy.name}"], (2,), [copy.name, "--out"],
                cwd)


def _signal_cases(cwd: Path) -> Iterator[Case]:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        yield Case(f"cli/simulate --duration 3600 + {sig.name}", "cli", partial(_interrupted, sig, cwd), "cli",
                   timeout=25.0)


def cases(files: Files, mcap: Path) -> Iterator[Case]:
    """Every command-line case (none when the binary is missing: see :func:`available`)."""
    if not available():
        return
    cwd = files.root / "cli-cwd"
    cwd.mkdir(exist_ok=True)
    scenario = files.path("cli-scenario.toml")
    scenario.write_text(__import__("quadcart").Scenario.default().to_toml())
    yield from _plain_cases(cwd, mcap, scenario)
    yield from _number_cases(cwd)
    yield from _file_cases(files, cwd, mcap, scenario)
    yield from _out_cases(cwd, mcap, scenario)
    yield from _sweep_cases(files, cwd, scenario)
    yield from _signal_cases(cwd)
