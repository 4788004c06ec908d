"""``hubbeam simulate``: time histories under prescribed spin-up (``spinup``) or hub torque (``torque``).

Writes ``DIR/history.csv`` (t, θ, θ̇ and the tip quantities), ``DIR/summary.json``, PNG plots,
``DIR/case.toml`` and ``DIR/manifest.json`` when ``--out DIR`` is given, and prints a short
summary. The options are turned into a `Case` and run by `hubbeam.runner.run_case`, the code
path of ``hubbeam run``, so ``--save-case FILE`` writes a case that repeats the run exactly. A run
that diverges prints what happened and what to try, writes the history computed until then
(marked incomplete in the summary) and exits with code 3; Ctrl-C does the same with status
``interrupted at t = …`` and exit code 130.
"""

from __future__ import annotations

import argparse
import sys
import time

from ..analyses.dynamics import DEFAULT_DT, DEFAULT_DT_TORQUE, DEFLECTION_LIMIT
from ..analyses.results import DEFAULT_WINDOW
from ..case import Case
from ..errors import ParameterError
from ..integrators import INTEGRATORS
from ..params import Hub
from ..runner import EXIT_DIVERGED, EXIT_INTERRUPTED, run_case
from .common import (CLI_SOURCE, add_model_options, add_save_case_option, float_list, model_tables,
                     prepared_case, print_warnings)

__all__ = ["add_parser", "run", "case_from_args", "ProgressBar", "EXIT_DIVERGED", "EXIT_INTERRUPTED",
           "print_summary"]
#: hub inertia of torque-driven runs when --hub-inertia is not given [kg m²]
TORQUE_HUB_INERTIA = 10.0


class ProgressBar:
    """A one-line progress bar on a terminal's stderr, shown only once a run has taken > `delay` s."""

    def __init__(self, label: str, stream=None, delay: float = 1.0, width: int = 30):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label, self.delay, self.width = label, delay, width
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        if elapsed < self.delay:
            return
        fraction = min(max(float(fraction), 0.0), 1.0)
        done = int(round(self.width * fraction))
        eta = elapsed / fraction - elapsed if fraction > 0 else float("nan")
        self.stream.write(f"\r{self.label} [{'#' * done}{'.' * (self.width - done)}] {100 * fraction:5.1f}% "
                          f"{elapsed:6.1f} s elapsed, ~{eta:5.1f} s left ")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False


def _add_run_options(p: argparse.ArgumentParser, default_dt: float) -> None:
    r = p.add_argument_group("time integration")
    r.add_argument("--t-end", type=float, default=20.0, help="end time [s] (default: 20)")
    r.add_argument("--integrator", default="generalized-alpha", choices=list(INTEGRATORS),
                   help="generalized-alpha (default; implicit, second order), newmark (average acceleration), "
                        "radau / bdf (scipy solve_ivp, adaptive reference)")
    r.add_argument("--dt", type=float, default=None,
                   help=f"largest time step [s] of the fixed-step integrators, or the output spacing of "
                        f"radau/bdf (default: {default_dt:g})")
    r.add_argument("--rho-inf", type=float, default=None,
                   help="generalized-alpha: spectral radius at infinite frequency, in [0, 1] (default: 0.9)")
    r.add_argument("--beta", type=float, default=None, help="newmark: beta, in (0, 0.5] (default: 0.25)")
    r.add_argument("--gamma", type=float, default=None, help="newmark: gamma, in [0.5, 1] (default: 0.5)")
    r.add_argument("--newton-rtol", type=float, default=None,
                   help="generalized-alpha/newmark: Newton's relative tolerance on the accelerations, in (0, 0.1] "
                        "(default: 1e-9; torque-driven and exact models)")
    r.add_argument("--newton-max-iter", type=int, default=None,
                   help="generalized-alpha/newmark: Newton iterations per step before the step fails, in [1, 100] "
                        "(default: 12)")
    r.add_argument("--rtol", type=float, default=None, help="radau/bdf: relative tolerance (default: 1e-6)")
    r.add_argument("--atol", type=float, default=None, help="radau/bdf: absolute tolerance [SI] (default: 1e-9)")
    r.add_argument("--save-every", type=int, default=1, help="keep every k-th step in the history (default: 1)")
    r.add_argument("--deflection-limit", type=float, default=DEFLECTION_LIMIT,
                   help=f"a run has diverged once |tip w2| or |tip u1| exceeds this many beam lengths "
                        f"(default: {DEFLECTION_LIMIT:g})")
    o = p.add_argument_group("output")
    o.add_argument("--out", default=None, metavar="DIR",
                   help="write DIR/history.csv, DIR/summary.json and PNG plots (default: print the summary only)")
    o.add_argument("--window", default=f"{DEFAULT_WINDOW[0]:g},{DEFAULT_WINDOW[1]:g}", metavar="T0,T1",
                   help="steady-state window for the amplitude (half peak-to-peak) [s] (default: 15,20, as the "
                        "paper's Tables 4-5)")
    o.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    add_save_case_option(o)


def add_parser(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="time histories: prescribed spin-up or torque-driven hub",
        description="Time-domain simulation of the hub-beam system (SPEC.md sections 3, 3a, 3b).",
    )
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    s = kinds.add_parser(
        "spinup",
        help="prescribed spin-up (paper eq. 32)",
        description=("Prescribed hub rotation: theta_dot = Omega0 t/Ts - Omega0/(2 pi) sin(2 pi t/Ts) for t <= Ts, "
                     "Omega0 afterwards (paper eq. 32). The beam's axial and bending deformations follow from "
                     "SPEC.md section 3a."),
    )
    s.add_argument("--omega", type=float, required=True, help="final spin speed Omega0 [rad/s] (paper: 4, 10, 20)")
    s.add_argument("--ramp-time", type=float, default=15.0, help="spin-up time Ts [s] (default: 15)")
    _add_run_options(s, DEFAULT_DT)
    add_model_options(s)
    s.set_defaults(func=run, kind="spinup")

    t = kinds.add_parser(
        "torque",
        help="torque-driven hub (paper eq. 33)",
        description=("Free overall motion driven by a hub torque tau = tau0 sin(2 pi t/T) for 0 <= t <= T, 0 afterwards "
                     "(paper eq. 33); the hub angle is unknown (full system of SPEC.md section 3). The paper states "
                     f"neither J_oh nor a: give --hub-inertia and --hub-radius (default J_oh = {TORQUE_HUB_INERTIA:g} "
                     "kg m^2, a = 0; J_oh = 0 leaves the hub only the tiny residual inertia the clamped shape "
                     "functions cannot carry, and the first-order model then breaks down at once)."),
    )
    t.add_argument("--tau0", type=float, required=True, help="torque amplitude tau0 [N m] (paper: 1, 10, 50)")
    t.add_argument("--period", type=float, default=10.0, help="torque pulse duration T [s] (default: 10)")
    t.add_argument("--theta-dot0", type=float, default=0.0, help="initial hub speed [rad/s] (default: 0)")
    _add_run_options(t, DEFAULT_DT_TORQUE)
    add_model_options(t)
    t.set_defaults(func=run, kind="torque")
    p.set_defaults(func=_help(p))


def _help(parser):
    def show(args) -> int:
        parser.print_help()
        return 2
    return show


#: integrator options of the command line: case-file key -> the integrators it applies to
_INTEGRATOR_OPTIONS = {
    "rho_inf": ("generalized-alpha",),
    "beta": ("newmark",), "gamma": ("newmark",),
    "newton_rtol": ("generalized-alpha", "newmark"), "newton_max_iter": ("generalized-alpha", "newmark"),
    "rtol": ("radau", "bdf"), "atol": ("radau", "bdf"),
}


def _integrator_options(args) -> dict:
    opts = {}
    for key, applies in _INTEGRATOR_OPTIONS.items():
        value = getattr(args, key)
        if value is None:
            continue
        if args.integrator not in applies:
            raise ParameterError(f"--{key.replace('_', '-')} applies to --integrator {' or '.join(applies)} only")
        opts[key] = value
    return opts


def _window(text: str) -> tuple[float, float]:
    vals = float_list(text, "--window")
    if len(vals) != 2 or not vals[1] > vals[0]:
        raise ParameterError(f"--window must be T0,T1 with T1 > T0, got {text!r}")
    return vals[0], vals[1]


def _fmt(v, unit="") -> str:
    return "-" if v is None else f"{v:.6g}{unit}"


def print_summary(h, window) -> None:
    """The run's summary on stdout: model, integrator, status, peaks, steady state."""
    s = h.summary(window)
    law = h.parameters.get("motion", h.parameters.get("torque", {})).get("label", "")
    coupling = "" if h.model.coupling in h.model.label else f", {h.model.coupling} coupling"
    print(f"{h.model.label}{coupling}, {law}")
    loop = {True: ", compiled loop", False: ", Python-level loop"}.get(h.stats.get("compiled"), "")
    print(f"integrator {h.integrator}{loop}, dt = {h.dt:g} s, {h.stats.get('steps', h.t.size - 1)} steps, "
          f"wall time {h.wall_time:.3g} s" + (f", Newton iterations per step {h.stats['newton_iterations_mean']:.2f}"
                                              if "newton_iterations_mean" in h.stats else ""))
    print(f"status: {h.status}")
    print(f"peak |tip w2| = {_fmt(s['peak_abs_w2'], ' m')} at t = {_fmt(s['peak_abs_w2_time'], ' s')}; "
          f"peak |tip u1| = {_fmt(s['peak_abs_u1'], ' m')} at t = {_fmt(s['peak_abs_u1_time'], ' s')}")
    print(f"steady state {window[0]:g}-{window[1]:g} s: tip w2 amplitude (half peak-to-peak) = "
          f"{_fmt(s['steady_amplitude_w2'], ' m')}, tip u1 amplitude = {_fmt(s['steady_amplitude_u1'], ' m')}, "
          f"centre of u1 = {_fmt(s['steady_midrange_u1'], ' m')}")
    if h.analysis == "torque":
        print(f"final hub angle {s['final_theta']:.6g} rad, speed {s['final_theta_dot']:.6g} rad/s")


def case_from_args(args) -> Case:
    """The `Case` the options describe (validated: the options' own checks, then the case's)."""
    window = _window(args.window)
    opts = _integrator_options(args)
    if args.kind == "torque":
        inertia = TORQUE_HUB_INERTIA if args.hub_inertia is None else args.hub_inertia
        analysis = {"type": "torque", "tau0": args.tau0, "period": args.period, "t_end": args.t_end,
                    "theta_dot0": args.theta_dot0}
    else:
        inertia = 0.0 if args.hub_inertia is None else args.hub_inertia
        analysis = {"type": "spinup", "omega0": args.omega, "ramp_time": args.ramp_time, "t_end": args.t_end}
    data = model_tables(args, Hub(inertia=inertia, radius=args.hub_radius))
    if args.coupling != "exact":
        analysis["deflection_limit"] = args.deflection_limit
    elif args.deflection_limit != DEFLECTION_LIMIT:
        raise ParameterError("--deflection-limit does not apply to --coupling exact (its runs have no deflection bound)")
    data["analysis"] = analysis
    data["integrator"] = {"name": args.integrator, **({} if args.dt is None else {"dt": args.dt}), **opts}
    data["output"] = {"plots": not args.no_plots, "save_every": args.save_every, "window": list(window)}
    return Case.from_dict(data, source=CLI_SOURCE)


def run(args) -> int:
    case, model = prepared_case(args, case_from_args)
    bar = ProgressBar(f"{model.label}")
    try:
        outcome = run_case(case, args.out, progress=bar, model=model)
    finally:
        bar.close()
    history = outcome.result
    print_summary(history, tuple(case.output["window"]))
    if args.out:
        for path in outcome.files.values():
            print(f"wrote {path}")
    print_warnings(f"simulate {args.kind}", outcome.warnings)
    if outcome.message:
        print(f"hubbeam simulate {args.kind}: {outcome.message}", file=sys.stderr)
    return outcome.exit_code
