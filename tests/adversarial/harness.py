"""The adversarial campaign's harness: cases, forked children, outcomes.

A :class:`Case` is a callable taking no arguments plus what the error
contract expects of it (``docs/limits.md``, ``_core.pyi``):

- ``"finite"``: it returns, and every float it returns is finite;
- ``"error"``: it raises a :class:`quadcart.QuadcartError` (or, for a value
  of the wrong *type*, a ``TypeError``; for a missing file an ``OSError``)
  whose message names the argument (one of ``Case.names``, or by the
  prefix rule a quoted parent or indexed element of ``Case.argument``);
- ``"either"``: a finite result or such a clear error;
- ``"interrupt"``: a SIGINT sent after ``Case.signal_after`` seconds ends it
  with ``KeyboardInterrupt`` within ``Case.timeout``;
- ``"cli"``: the callable runs the command line and returns a
  :class:`CliRun`, judged by :func:`classify_cli` (exit codes 0 / 2 / 130).

The parent imports quadcart and numpy once and forks one child per case
(:func:`run_cases`, two at a time): the child sets ``RLIMIT_AS``, runs the
callable and writes its outcome as JSON to a pipe; the parent kills it
after ``Case.timeout`` seconds and classifies what it saw.
"""

from __future__ import annotations

import gc
import json
import math
import numbers
import os
import re
import resource
import select
import signal
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

Expect = Literal["finite", "error", "either", "interrupt", "cli"]

MEMORY_LIMIT = 2 * 1024**3
"""``RLIMIT_AS`` of every child, bytes."""

DEFAULT_TIMEOUT = 10.0
"""Seconds a child may run before it is killed and counted as a hang."""

INTERRUPT_LATENCY = 2.0
"""Seconds within which SIGINT must end a long call with KeyboardInterrupt
(the default; a case may allow more, ``Case.interrupt_latency``)."""

PARALLEL = 2
"""Children running at once (the machine has two cores)."""

# Outcomes. "ok" passes; every other one is a failure of the contract.
OK = "ok"
CRASH = "crash"
HANG = "hang"
NAN = "nan"
SILENT_ACCEPT = "silent_accept"
WRONG_ERROR_TYPE = "wrong_error_type"
NAMES_NOTHING = "message_names_nothing"
LONG_NUMBER = "unformatted_number"
IGNORED_INTERRUPT = "ignored_interrupt"
WRONG_EXIT = "wrong_exit_code"
BAD_STDERR = "bad_stderr"
UNFINISHED_LOG = "unfinished_log"

# Where a non-finite output is documented (``_core.pyi``): NIS is NaN before
# the first update, corridor widths are inf for none, PX4 figures the log
# lacks are NaN.
DOCUMENTED_NONFINITE = ("nis", "corridor")

# A float printed in full (1e300 as 301 digits); integers a caller passed
# (up to 2^128, 39 digits) may be echoed as given.
_LONG_NUMBER = re.compile(r"\d{40,}")


@dataclass(frozen=True)
class Case:
    """One adversarial input: what to run and what the contract expects."""

    id: str
    area: str
    run: Callable[[], Any]
    expect: Expect
    names: tuple[str, ...] = ()
    """Substrings one of which the error message must contain."""
    argument: str = ""
    """The argument's or field's path (``rotor[0].max_thrust``, ``yaw``): a
    message naming it, a parent or an indexed element of it also names it
    (rule 1, :func:`names_path`)."""
    all_of: tuple[str, ...] = ()
    """Alternatively, substrings all of which it contains (``body`` and ``mass``)."""
    type_error_ok: bool = False
    """The input has the wrong type, so a ``TypeError`` is also fine."""
    os_error_ok: bool = False
    """The input is a path, so ``OSError`` (missing file, ...) is also fine."""
    timeout: float = DEFAULT_TIMEOUT
    signal_after: float = 0.0
    """``"interrupt"``: seconds before the parent sends SIGINT."""
    interrupt_latency: float = INTERRUPT_LATENCY
    """``"interrupt"``: seconds after SIGINT by which KeyboardInterrupt must come."""
    divergence_ok: bool = False
    """A finite but absurd input to the estimator: an ``EstimatorError`` saying
    the filter diverged is a clear error too (rule 2)."""
    allow_nonfinite: tuple[str, ...] = DOCUMENTED_NONFINITE


@dataclass(frozen=True)
class CliRun:
    """What one run of the command line did (returned by a ``"cli"`` case)."""

    returncode: int
    stderr: str
    expect_codes: tuple[int, ...]
    """Acceptable exit codes: (0,), (2,), (0, 2) or (130,)."""
    log_finished: bool | None = None
    """For an interrupted ``simulate``: its MCAP log reads with a summary."""
    log_note: str = ""


@dataclass
class Result:
    """A case's outcome as the parent classified it."""

    case: Case
    outcome: str
    kind: str  # returned / raised / died / timeout / cli
    detail: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        return self.outcome != OK


# ---- the child -------------------------------------------------------------------


def nonfinite_paths(value: Any, path: str = "", depth: int = 0, seen: set[int] | None = None) -> list[str]:
    """Paths of every non-finite float in ``value`` (arrays, containers, and the
    public properties of quadcart's own objects)."""
    seen = set() if seen is None else seen
    if depth > 6 or id(value) in seen:
        return []
    if isinstance(value, (bool, str, bytes, type(None))):
        return []
    if isinstance(value, numbers.Real):
        return [] if math.isfinite(float(value)) else [path or "<result>"]
    if isinstance(value, complex):
        return [path or "<result>"]
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            return [path or "<result>"]
        if value.dtype == object:
            return [p for i, v in enumerate(value.flat) for p in nonfinite_paths(v, f"{path}[{i}]", depth + 1, seen)]
        return []
    seen.add(id(value))
    if isinstance(value, Mapping):
        return [p for k, v in value.items() for p in nonfinite_paths(v, f"{path}.{k}", depth + 1, seen)]
    if isinstance(value, (list, tuple)):
        return [p for i, v in enumerate(value) for p in nonfinite_paths(v, f"{path}[{i}]", depth + 1, seen)]
    if type(value).__module__.startswith("quadcart"):
        return [p for name, v in _properties(value) for p in nonfinite_paths(v, f"{path}.{name}", depth + 1, seen)]
    return []


def _properties(obj: Any) -> Iterable[tuple[str, Any]]:
    """Public data attributes (properties) of a quadcart object, and its
    ``to_dict()`` (a Scenario's numbers are only there)."""
    if callable(getattr(obj, "to_dict", None)):
        try:
            yield "to_dict()", obj.to_dict()
        except Exception:  # noqa: BLE001 - a failing to_dict is not output
            pass
    for name in dir(type(obj)):
        if name.startswith("_"):
            continue
        try:
            value = getattr(obj, name)
        except Exception:  # noqa: BLE001 - a property that raises is not output
            continue
        if not callable(value):
            yield name, value


def _documented(path: str, allowed: Sequence[str]) -> bool:
    return any(f".{name}" in path or path.startswith(name) for name in allowed)


def _child(case: Case, write_fd: int) -> None:
    """Runs in the forked child: limit memory, run, report as JSON, exit."""
    report: dict[str, Any]
    try:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
        signal.signal(signal.SIGINT, signal.default_int_handler)
        os.environ["MPLBACKEND"] = "Agg"
        warnings.simplefilter("ignore")  # documented warnings (a truncated log) are not outcomes
        start = time.monotonic()
        try:
            value = case.run()
        except BaseException as err:  # noqa: BLE001 - reporting every exception is the point
            report = {
                "kind": "raised",
                "type": type(err).__name__,
                "mro": [c.__name__ for c in type(err).__mro__],
                "message": str(err)[:2000],
                "where": traceback.format_exc(limit=-3)[-600:],
            }
        else:
            if isinstance(value, CliRun):
                report = {"kind": "cli", "cli": value.__dict__}
            else:
                bad = [p for p in nonfinite_paths(value) if not _documented(p, case.allow_nonfinite)]
                report = {"kind": "returned", "nonfinite": bad[:5], "type": type(value).__name__}
        report["seconds"] = time.monotonic() - start
        payload = json.dumps(report, default=str).encode()
    except BaseException as err:  # noqa: BLE001
        payload = json.dumps({"kind": "raised", "type": "HarnessError", "mro": [], "message": repr(err)}).encode()
    try:
        os.write(write_fd, payload)
    finally:
        os._exit(0)


# ---- classification --------------------------------------------------------------


_QUOTES = "`'\""
_PATH_PART = re.compile(r"\[[^\]]*\]|[^.\[]+")


def path_prefixes(path: str) -> list[str]:
    """``a.b[3].c`` -> ``a``, ``a.b``, ``a.b[3]``, ``a.b[3].c``."""
    prefixes, end = [], 0
    for part in _PATH_PART.finditer(path):
        end = part.end()
        prefixes.append(path[:end])
    return prefixes


def names_path(path: str, message: str) -> bool:
    """Rule 1 (the prefix rule): a message names the argument ``path`` when it
    quotes (`` ` ``, ``'`` or ``"``) one of its prefixes on path components
    (``rotor`` or ``rotor[0]`` for ``rotor[0].max_thrust``; ``cart`` for
    ``cart.initial_angle``), or an indexed element of it (``yaw[2]`` for
    ``yaw``). Unquoted, a short prefix would match ordinary words (``rotors``)."""
    if not path:
        return False
    quoted = "|".join(re.escape(p) for p in path_prefixes(path))
    pattern = rf"[{_QUOTES}](?:{quoted}|{re.escape(path)}\[[^\]{_QUOTES}]*\][^{_QUOTES}\s]*)[{_QUOTES}]"
    return re.search(pattern, message) is not None


def _names_it(case: Case, message: str) -> bool:
    if not case.names and not case.all_of:
        return True
    if case.all_of and all(part in message for part in case.all_of):
        return True
    if names_path(case.argument, message):
        return True
    return any(name in message for name in case.names)


def _diverged(case: Case, mro: set[str], message: str) -> bool:
    """Rule 2: the estimator given a finite but absurd input (a huge gyro,
    accel, imu_position or dt) may stop with an ``EstimatorError`` saying the
    filter diverged (at a sample or not): a clear runtime error, not one that
    names nothing."""
    return case.divergence_ok and "EstimatorError" in mro and "diverged" in message


def classify_error(case: Case, report: Mapping[str, Any]) -> tuple[str, str]:
    """Outcome of a case that raised."""
    mro = set(report.get("mro", []))
    message = f"{report['type']}: {report['message']}"
    if case.expect == "interrupt":
        if "KeyboardInterrupt" not in mro:
            return WRONG_ERROR_TYPE, message
        late = report.get("seconds", 0.0) - case.signal_after
        if late > case.interrupt_latency:
            return IGNORED_INTERRUPT, f"KeyboardInterrupt only {late:.3g} s after SIGINT (the call ran to its end?)"
        return OK, message
    if case.expect == "finite":
        return WRONG_ERROR_TYPE, message
    allowed = "QuadcartError" in mro
    allowed = allowed or (case.type_error_ok and "TypeError" in mro)
    allowed = allowed or (case.os_error_ok and "OSError" in mro)
    if not allowed:
        return WRONG_ERROR_TYPE, message
    if not _names_it(case, report["message"]) and not _diverged(case, mro, report["message"]):
        return NAMES_NOTHING, message
    if _LONG_NUMBER.search(report["message"]):
        return LONG_NUMBER, message
    return OK, message


def classify_return(case: Case, report: Mapping[str, Any]) -> tuple[str, str]:
    """Outcome of a case that returned."""
    if case.expect == "interrupt":
        return IGNORED_INTERRUPT, f"returned {report.get('type')} after {report.get('seconds', 0):.3g} s"
    if case.expect == "error":
        return SILENT_ACCEPT, f"returned {report.get('type')}"
    if report.get("nonfinite"):
        return NAN, f"non-finite output at {', '.join(report['nonfinite'])}"
    return OK, f"returned {report.get('type')}"


def classify_cli(case: Case, run: Mapping[str, Any]) -> tuple[str, str]:
    """Outcome of a command-line case: exit code, stderr, finished log."""
    code, stderr = run["returncode"], run["stderr"]
    lines = [line for line in stderr.splitlines() if line.strip()]
    detail = f"exit {code}: {' | '.join(lines)[:300]}"
    if code < 0 or "panicked at" in stderr:
        return CRASH, detail
    if code not in run["expect_codes"]:
        return (SILENT_ACCEPT if code == 0 else WRONG_EXIT), detail
    if code == 2:
        if len(lines) != 1:
            return BAD_STDERR, detail
        if not _names_it(case, lines[0]):
            return NAMES_NOTHING, detail
        if _LONG_NUMBER.search(lines[0]):
            return LONG_NUMBER, detail
    if code == 130 and run.get("log_finished") is False:
        return UNFINISHED_LOG, f"{detail}; {run.get('log_note', '')}"
    return OK, detail


def _classify(case: Case, raw: bytes, status: int, timed_out: bool, seconds: float) -> Result:
    if timed_out:
        return Result(case, HANG, "timeout", f"killed after {case.timeout:.3g} s", seconds)
    if not raw:
        why = f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status) else f"exit {os.WEXITSTATUS(status)}"
        return Result(case, CRASH, "died", f"child died without a report ({why})", seconds)
    report = json.loads(raw)
    if report["kind"] == "raised":
        outcome, detail = classify_error(case, report)
    elif report["kind"] == "cli":
        outcome, detail = classify_cli(case, report["cli"])
    else:
        outcome, detail = classify_return(case, report)
    return Result(case, outcome, report["kind"], detail, seconds)


# ---- the parent ------------------------------------------------------------------


@dataclass
class _Running:
    case: Case
    pid: int
    fd: int
    started: float
    data: bytearray = field(default_factory=bytearray)
    signalled: bool = False


def _start(case: Case) -> _Running:
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child never returns from here
        os.close(read_fd)
        _child(case, write_fd)
    os.close(write_fd)
    return _Running(case, pid, read_fd, time.monotonic())


def _finish(run: _Running, timed_out: bool) -> Result:
    if timed_out:
        os.kill(run.pid, signal.SIGKILL)
    _, status = os.waitpid(run.pid, 0)
    os.close(run.fd)
    seconds = time.monotonic() - run.started
    return _classify(run.case, bytes(run.data), status, timed_out, seconds)


def _alone(case: Case) -> bool:
    """An ``"interrupt"`` case measures a latency (rule 6: within 3 s of SIGINT
    for ``plan``): it runs with no other child beside it, so that the time
    measured is the call's, not the load of its neighbours on two cores."""
    return case.expect == "interrupt"


def run_cases(
    cases: Sequence[Case], parallel: int = PARALLEL, progress: Callable[[Result], None] | None = None
) -> list[Result]:
    """Runs every case in its own forked child, ``parallel`` at a time."""
    gc.collect()
    gc.freeze()  # the children share the parent's pages; no collector touches them
    pending = list(reversed(cases))
    running: dict[int, _Running] = {}
    results: list[Result] = []
    while pending or running:
        while pending and len(running) < parallel:
            if running and (_alone(pending[-1]) or any(_alone(r.case) for r in running.values())):
                break
            run = _start(pending.pop())
            running[run.fd] = run
        ready, _, _ = select.select(list(running), [], [], 0.02)
        done: list[Result] = []
        for fd in ready:
            chunk = os.read(fd, 1 << 16)
            if chunk:
                running[fd].data.extend(chunk)
            else:
                done.append(_finish(running.pop(fd), timed_out=False))
        now = time.monotonic()
        for fd, run in list(running.items()):
            elapsed = now - run.started
            if run.case.expect == "interrupt" and not run.signalled and elapsed >= run.case.signal_after:
                os.kill(run.pid, signal.SIGINT)
                run.signalled = True
            if elapsed > run.case.timeout:
                done.append(_finish(running.pop(fd), timed_out=True))
        results.extend(done)
        if progress is not None:
            for result in done:
                progress(result)
    order = {case.id: i for i, case in enumerate(cases)}
    return sorted(results, key=lambda r: order[r.case.id])


# ---- counts ----------------------------------------------------------------------


def counts(results: Sequence[Result]) -> dict[str, int]:
    """The campaign's counts (issue #15's closing note)."""
    outcomes = Counter(r.outcome for r in results)
    clear_errors = sum(1 for r in results if r.outcome == OK and r.kind == "raised" and r.case.expect != "interrupt")
    finite = sum(1 for r in results if r.outcome == OK and r.kind == "returned")
    return {
        "inputs_tried": len(results),
        "passed": outcomes[OK],
        "clear_errors": clear_errors,
        "finite_returns": finite,
        "command_line_ok": sum(1 for r in results if r.outcome == OK and r.kind == "cli"),
        "interrupts_honoured": sum(1 for r in results if r.outcome == OK and r.case.expect == "interrupt"),
        "crashes": outcomes[CRASH],
        "hangs": outcomes[HANG],
        "nan_outputs": outcomes[NAN],
        "silent_accepts": outcomes[SILENT_ACCEPT],
        "wrong_error_types": outcomes[WRONG_ERROR_TYPE],
        "messages_naming_nothing": outcomes[NAMES_NOTHING],
        "unformatted_numbers": outcomes[LONG_NUMBER],
        "ignored_interrupts": outcomes[IGNORED_INTERRUPT],
        "wrong_exit_codes": outcomes[WRONG_EXIT],
        "bad_stderr": outcomes[BAD_STDERR],
        "unfinished_logs": outcomes[UNFINISHED_LOG],
    }


PROPERTY_RESULTS: list[Result] = []
"""Every example the property-based tests (``test_hypothesis.py``) ran, for
the counts in pytest's terminal summary."""


def failure_lines(results: Iterable[Result]) -> list[str]:
    """One line per failed case: id, outcome, detail."""
    return [f"{r.case.id}: {r.outcome}: {r.detail[:240]}" for r in results if r.failed]
