"""quadcart against its peers, side by side, in one process.

Run through `scripts/bench-peers`, which makes the virtual environment with
quadcart's wheel and the peers of `requirements.txt`. Four comparisons
(`planning`, `corridor`, `closed_loop`, `ekf`), each checking that the
answers agree before it compares times; a markdown report with the machine,
the date and the command, optionally also spliced into `docs/benchmarks.md`
between `<!-- peers:begin -->` and `<!-- peers:end -->`.

Exit status: 0, or 1 when an answer differs or a candidate fails (a peer that
is not installed is reported, not an error).
"""

from __future__ import annotations

import os

# Single-threaded BLAS and solvers, before numpy is imported anywhere.
THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "RAYON_NUM_THREADS",
)
for _var in THREAD_VARIABLES:
    os.environ[_var] = "1"

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import quadcart  # noqa: E402
from common import Config, Section, version  # noqa: E402
from harness import fmt_factor, table  # noqa: E402

BEGIN, END = "<!-- peers:begin -->", "<!-- peers:end -->"
PEERS = ("rotorpy", "cvxopt", "minsnap-trajectories", "spline-trajectory", "filterpy", "cvxpy", "clarabel")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def memory() -> str:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return f"{int(line.split()[1]) / 2**20:.0f} GiB"
    except OSError:
        pass
    return "?"


def blas() -> str:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "BLAS: threadpoolctl not installed"
    parts = []
    for lib in threadpool_info():
        if lib.get("user_api") != "blas":
            continue
        arch = lib.get("architecture")
        parts.append(
            f"{lib.get('internal_api')} {lib.get('version')}"
            + (f" ({arch})" if arch else "")
            + f", {lib.get('num_threads')} thread(s)"
        )
    return "BLAS: " + ("; ".join(sorted(set(parts))) or "none found")


def load() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def targets(sections: dict[str, Section]) -> tuple[str, list[str]]:
    """The issue's targets against the measurements: a table, and the missed ones."""
    rows: list[list[str]] = []
    missed: list[str] = []

    def add(
        what: str,
        need: str,
        got: float | None,
        ok: bool | None,
        shown: str | None = None,
        need_value: float | None = None,
    ) -> None:
        if got is None or ok is None:
            rows.append([what, need, "not measured", "–"])
            return
        status = "met" if ok else "missed"
        if not ok and need_value:
            status += f" by {100 * (1 - got / need_value):.0f} %"
        rows.append([what, need, shown if shown is not None else fmt_factor(got), status])
        if not ok:
            missed.append(f"{what}: {need}, measured {shown if shown is not None else fmt_factor(got)}")

    def add_speedup(what: str, need: str, peer: float | None, ours: float | None, least: float) -> None:
        """A row for `peer / ours ≥ least` (times per call), "not measured" without both."""
        if ours and peer:
            add(what, need, peer / ours, peer / ours >= least, None, least)
        else:
            add(what, need, None, None)

    plan = sections["planning"].values if "planning" in sections else {}
    for m, need in ((19, 100.0), (99, 1000.0)):
        ours = plan.get(f"time {m} quadcart")
        for name in ("rotorpy MinSnap", "minsnap-trajectories"):
            t = plan.get(f"time {m} {name}")
            add_speedup(f"planning, {m} segments, vs {name}", f"≥ {need:.0f}×", t, ours, need)
    for m in (4, 19, 99, 999):
        ours = plan.get(f"time {m} quadcart")
        t = plan.get(f"time {m} spline-trajectory")
        add_speedup(
            f"planning, {m} segments, vs spline-trajectory", "≤ 2× its time (ratio ≥ 0.5×)", t, ours, 0.5
        )
    corr = sections["corridor"].values if "corridor" in sections else {}
    for m in (19, 99):
        ours, t = corr.get(f"time {m} quadcart"), corr.get(f"time {m} cvxpy + Clarabel")
        add_speedup(f"corridor, {m} segments, vs cvxpy + Clarabel", "≥ 10×", t, ours, 10.0)
        rel = corr.get(f"cost {m} cvxpy + Clarabel")
        add(
            f"corridor, {m} segments, equal cost",
            "relative difference ≤ 1e-6",
            rel,
            None if rel is None else rel <= 1e-6,
            None if rel is None else f"{rel:.1e}",
        )
    sim = sections["closed_loop"].values if "closed_loop" in sections else {}
    for rate in (100, 222):
        r = sim.get(f"rtf ratio {rate}")
        add(
            f"simulation, {rate} Hz control, real-time factor vs rotorpy at {rate} Hz",
            "≥ 200×",
            r,
            None if r is None else r >= 200.0,
            None,
            200.0,
        )
        ours, peer = sim.get(f"rmse quadcart {rate} Hz"), sim.get(f"rmse rotorpy {rate} Hz")
        if ours is not None and peer is not None:
            add(
                f"simulation, {rate} Hz, tracking RMSE",
                "no worse than rotorpy",
                ours,
                ours <= peer,
                f"{1e3 * ours:.3g} mm vs {1e3 * peer:.3g} mm",
            )
        else:
            add(f"simulation, {rate} Hz, tracking RMSE", "no worse than rotorpy", None, None)
    ekf = sections["ekf"].values if "ekf" in sections else {}
    ours = ekf.get("quadcart `ParameterEkf.update`")
    peer = ekf.get("filterpy `ExtendedKalmanFilter` (numpy)")
    add_speedup("EKF step vs filterpy", "≥ 50×", peer, ours, 50.0)
    return table(["target", "required", "measured", "status"], rows), missed


def report(
    sections: dict[str, Section], cfg: Config, command: str, started: dict[str, str], wall: float
) -> str:
    now = datetime.datetime.now(datetime.UTC)
    versions = ", ".join(f"{p} {version(p)}" for p in PEERS)
    rev = os.environ.get("BENCH_PEERS_REVISION")
    revision = f" ({rev})" if rev else ""
    lines = [
        "## Against peers (`scripts/bench-peers`)",
        "",
        "```sh",
        command,
        "```",
        "",
        f"Measured on {now:%Y-%m-%d}, `nproc` = {len(os.sched_getaffinity(0))}, "
        f"{cpu_model()}, {memory()}; load average (1 / 5 / 15 min) {started['load']} before and "
        f"{load()} after; {wall:.0f} s in all. Python {platform.python_version()}, numpy {np.__version__}, "
        f"{started['blas']}; quadcart {getattr(quadcart, '__version__', '?')}{revision}; {versions}.",
        "",
        "Everything in one process, single-threaded (`OMP_NUM_THREADS=1` and the like set before numpy is "
        "imported; Clarabel with `max_threads = 1`). Each comparison warms every candidate up, then times "
        f"{cfg.repeats if not cfg.quick else 1} repeats round-robin in rotating order, each a batch of calls "
        "lasting at least "
        f"{cfg.timing()['min_batch'] * 1e3:.0f} ms; the time is the median per call with ± half the "
        "interquartile range; a candidate slower than its budget gets fewer repeats (shown). Only answers "
        "that agree with quadcart's are compared.",
        "",
    ]
    if cfg.quick:
        lines += ["Smoke run (`--quick`): each comparison once, on its smallest size; not a measurement.", ""]
    else:
        tab, missed = targets(sections)
        lines += ["### Targets", "", tab, ""]
    for key in ("planning", "corridor", "closed_loop", "ekf"):
        if key in sections:
            lines.append(sections[key].markdown(3))
    unavailable = [u for s in sections.values() for u in s.unavailable]
    if unavailable:
        lines += ["Not available in this environment: " + "; ".join(unavailable) + ".", ""]
    return "\n".join(lines).rstrip() + "\n"


def write_docs(path: Path, section: str) -> None:
    text = path.read_text()
    if BEGIN not in text or END not in text or text.index(BEGIN) > text.index(END):
        raise SystemExit(f"{path}: no {BEGIN} … {END} markers to replace")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + section + END + tail)


def main() -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--quick", action="store_true", help="each comparison once on its smallest size (smoke test)"
    )
    ap.add_argument("--repeats", type=int, default=15, help="timed repeats per candidate (default 15)")
    ap.add_argument("--min-batch", type=float, default=0.05, help="seconds per timed batch (default 0.05)")
    ap.add_argument(
        "--budget", type=float, default=60.0, help="seconds per candidate and problem (default 60)"
    )
    ap.add_argument(
        "--cap",
        type=float,
        default=300.0,
        help="skip a call estimated to take longer, in seconds (default 300)",
    )
    ap.add_argument(
        "--only",
        action="append",
        choices=("planning", "corridor", "closed_loop", "ekf"),
        help="run only these comparisons (repeatable)",
    )
    ap.add_argument(
        "--out", type=Path, default=here / "results.md", help="the report (default results.md here)"
    )
    ap.add_argument(
        "--write-docs",
        type=Path,
        metavar="BENCHMARKS_MD",
        help="also replace the marked section of this file (docs/benchmarks.md)",
    )
    args = ap.parse_args()
    if args.write_docs and (args.quick or args.only):
        ap.error("--write-docs needs a full run (no --quick, no --only)")
    cfg = Config(
        quick=args.quick, repeats=args.repeats, min_batch=args.min_batch, budget=args.budget, cap=args.cap
    )
    command = os.environ.get("BENCH_PEERS_COMMAND") or " ".join(["python", *sys.argv])
    started = {"load": load(), "blas": blas()}
    t0 = time.perf_counter()
    import closed_loop
    import corridor
    import ekf
    import planning

    modules = {"planning": planning, "corridor": corridor, "closed_loop": closed_loop, "ekf": ekf}
    sections: dict[str, Section] = {}
    for key, mod in modules.items():
        if args.only and key not in args.only:
            continue
        print(f"bench-peers: {key} ...", flush=True)
        s0 = time.perf_counter()
        sections[key] = mod.run(cfg)
        print(sections[key].markdown(3), flush=True)
        print(f"bench-peers: {key} took {time.perf_counter() - s0:.0f} s", flush=True)
    text = report(sections, cfg, command, started, time.perf_counter() - t0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("# quadcart against its peers\n\n" + text.split("\n", 1)[1].lstrip("\n"))
    print(f"bench-peers: report written to {args.out}")
    if not cfg.quick:
        tab, missed = targets(sections)
        print("\n" + tab + "\n")
        for m in missed:
            print(f"bench-peers: target missed: {m}")
    if args.write_docs:
        write_docs(args.write_docs, text)
        print(f"bench-peers: section replaced in {args.write_docs}")
    failures = [f for s in sections.values() for f in s.failures]
    for f in failures:
        print(f"bench-peers: FAILED: {f}", file=sys.stderr)
    for u in (u for s in sections.values() for u in s.unavailable):
        print(f"bench-peers: not available: {u}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
