"""Speed and accuracy of the time integration (issue 4), printed in one run.

1. Spin-up to Ω0 = 10 rad/s over 20 s (paper eq. 32, T_s = 15 s), every registered method at the
   paper's settings (FEM 10 elements, AMM 3 modes, PIM/RPIM 11 nodes, NS-PIM 81 nodes; other
   registered methods at their default size): wall time of generalized-α at the default step
   (compiled step loop, and the Python-level loop of the same scheme as with ``HUBBEAM_JIT=0``),
   of Newmark at the same step, and of scipy ``solve_ivp(method="Radau", rtol=1e-6)`` on the same
   equations (with scipy's default atol = 1e-6, and with atol = 1e-9), each with its error of the
   steady-state amplitude (half peak-to-peak of tip w2 over 15–20 s) against a converged run of
   the same model (generalized-α, step 5e-4 s).
2. The step sweep behind the default step: FEM-10 at Ω0 = 10 and 20 rad/s.
3. ρ∞ of generalized-α: its effect on the amplitude at the default step.
4. Torque-driven 20 s runs (paper eq. 33, τ0 = 1, 10, 50 N m, J_oh = 10 kg m², a = 0) for every
   method at the paper's settings (compiled loop and Python-level loop), and the Radau baseline
   for FEM-10.

Run:  .venv/bin/python benchmarks/bench_dynamics.py [--quick] [--blas-threads N] [--repeats R]

The systems are small (at most ~160 coordinates), so BLAS threads only add synchronisation; on
a shared machine their wake-ups can cost milliseconds per call. The script therefore pins BLAS
to one thread unless --blas-threads says otherwise (it applies to all integrators alike).
"""

from __future__ import annotations

import argparse
import os
import sys


def _args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="skip the slow references of the big models and the sweeps")
    p.add_argument("--blas-threads", type=int, default=1, help="BLAS threads (default 1; 0 = leave as configured)")
    p.add_argument("--repeats", type=int, default=3, help="repeats of each fast timing (best is reported)")
    return p.parse_args()


ARGS = _args() if __name__ == "__main__" else None
if ARGS is not None and ARGS.blas_threads > 0:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(ARGS.blas_threads)

import time  # noqa: E402

import numpy as np  # noqa: E402

import hubbeam as hb  # noqa: E402
from hubbeam import paper  # noqa: E402
from hubbeam.analyses.dynamics import DEFAULT_DT, DEFAULT_DT_TORQUE, simulate_prescribed, simulate_torque  # noqa: E402
from hubbeam.discretizations import get_method  # noqa: E402
from hubbeam.motion import SineTorquePulse, SpinUp  # noqa: E402

T_END, OMEGA0, WINDOW = 20.0, 10.0, (15.0, 20.0)
REF_DT = 5e-4
HUB_INERTIA = 10.0


def paper_models():
    out = []
    for name in hb.available_methods():
        n = paper.PAPER_METHODS.get(name, get_method(name).__dataclass_fields__["n"].default)
        out.append(hb.make_discretization(name, n))
    return out


def python_loop(fn):
    """fn() with the affine systems stepped by the Python-level loop (``HUBBEAM_JIT=0``)."""
    old = os.environ.get("HUBBEAM_JIT")
    os.environ["HUBBEAM_JIT"] = "0"
    try:
        return fn()
    finally:
        if old is None:
            del os.environ["HUBBEAM_JIT"]
        else:
            os.environ["HUBBEAM_JIT"] = old


def warm_up(seconds=1.0):
    """Compile (or load from numba's cache) the step loops, then keep the machine busy for `seconds`
    before anything is timed; returns the time of the first (compiling or loading) call.

    On this 2-core machine the first ~0.1-0.2 s of work in a process run at about half speed
    (measured: the first model timed took 20 ms a run, the same model 10 ms a few runs later),
    which would otherwise be charged to whichever run is timed first.
    """
    t0 = time.perf_counter()
    m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(inertia=HUB_INERTIA), hb.FEM(4))
    simulate_prescribed(m, SpinUp(1.0, 1.0), 0.1)
    simulate_torque(m, SineTorquePulse(1.0, 1.0), 0.1)
    first = time.perf_counter() - t0
    while time.perf_counter() - t0 < seconds:
        simulate_prescribed(m, SpinUp(10.0, 15.0), 20.0)
    return first


def timed(fn, repeats):
    best, result = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def amplitude(h):
    return h.steady_amplitude("tip_w2", WINDOW)


def spinup_table(repeats, quick):
    print(f"\n=== 1. Spin-up to {OMEGA0:g} rad/s, 0-{T_END:g} s, every method at the paper's settings ===")
    print(f"generalized-alpha (rho_inf = 0.9) and newmark at dt = {DEFAULT_DT:g} s; radau = solve_ivp(Radau, rtol=1e-6) "
          f"with atol = 1e-6 (scipy default) and 1e-9;")
    print(f"error = steady amplitude (half peak-to-peak of tip w2, 15-20 s) against generalized-alpha at dt = {REF_DT:g} s\n")
    head = (f"{'model':>9} {'n_dof':>5} {'amplitude[m]':>13} | {'gen-alpha':>9} {'err%':>7} {'py-loop':>8} | "
            f"{'newmark':>8} {'err%':>7} | "
            f"{'radau a=1e-6':>12} {'err%':>7} {'speed-up':>8} | {'radau a=1e-9':>12} {'err%':>7} {'speed-up':>8}")
    print(head)
    print("-" * len(head))
    rows = []
    for disc in paper_models():
        m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(), disc)
        big = m.na + m.nb > 100
        law = SpinUp(OMEGA0, 15.0)
        ref = None if (quick and big) else amplitude(simulate_prescribed(m, law, T_END, dt=REF_DT, save_every=4))
        t_ga, h_ga = timed(lambda: simulate_prescribed(m, law, T_END), repeats)
        t_py = timed(lambda: python_loop(lambda: simulate_prescribed(m, law, T_END)), repeats)[0]
        t_nm, h_nm = timed(lambda: simulate_prescribed(m, law, T_END, integrator="newmark"), repeats)
        radau = []
        for atol in (1e-6, 1e-9):
            if quick and (big or atol == 1e-9):
                radau.append((np.nan, None))
                continue
            radau.append(timed(lambda: simulate_prescribed(m, law, T_END, integrator="radau",
                                                           integrator_options={"rtol": 1e-6, "atol": atol}), 1))

        def err(h):
            return np.nan if h is None or ref is None else 100 * (amplitude(h) / ref - 1)

        line = (f"{disc.label:>9} {m.na + m.nb:5d} {amplitude(h_ga):13.7f} | {t_ga:8.4f}s {err(h_ga):+7.3f} "
                f"{t_py:7.4f}s | "
                f"{t_nm:7.4f}s {err(h_nm):+7.3f} |")
        for t_r, h_r in radau:
            line += f" {t_r:11.3f}s {err(h_r):+7.3f} {t_r / t_ga:7.1f}x |"
        print(line.rstrip("|"))
        rows.append((disc.label, t_ga, radau[0][0], err(h_ga), err(radau[0][1]), t_py))
    fem = next(r for r in rows if r[0].startswith("FEM"))
    print(f"\nFEM-10: generalized-alpha {fem[1] * 1e3:.1f} ms vs Radau(rtol=1e-6) {fem[2]:.3f} s -> "
          f"{fem[2] / fem[1]:.1f}x faster; amplitude errors {fem[3]:+.3f} % vs {fem[4]:+.3f} %; "
          f"the Python-level loop takes {fem[5] * 1e3:.1f} ms ({fem[5] / fem[1]:.1f}x the compiled one)")
    return rows


def step_sweep(repeats):
    print("\n=== 2. Step sweep, FEM-10, generalized-alpha (rho_inf = 0.9): steady amplitude error and wall time ===")
    m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(), hb.FEM(10))
    for omega0 in (10.0, 20.0):
        law = SpinUp(omega0, 15.0)
        ref = amplitude(simulate_prescribed(m, law, T_END, dt=REF_DT, save_every=4))
        print(f"Omega0 = {omega0:g} rad/s, converged amplitude {ref:.7f} m (paper Tables 4-5: "
              f"{next(r['amplitude'] for r in paper.method_comparison() if r['omega0'] == omega0 and r['method'] == 'fem'):g} m)")
        for dt in (0.04, 0.02, 0.015, 0.012, 0.01, 0.005, 0.0025):
            t, h = timed(lambda: simulate_prescribed(m, law, T_END, dt=dt), repeats)
            print(f"   dt = {dt:7.4f} s   error {100 * (amplitude(h) / ref - 1):+8.4f} %   wall {t * 1e3:7.1f} ms")


def rho_sweep():
    print(f"\n=== 3. rho_inf of generalized-alpha at dt = {DEFAULT_DT:g} s (FEM-10, Omega0 = 10 rad/s) ===")
    m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(), hb.FEM(10))
    law = SpinUp(OMEGA0, 15.0)
    ref = amplitude(simulate_prescribed(m, law, T_END, dt=REF_DT, save_every=4))
    for rho in (0.0, 0.5, 0.8, 0.9, 1.0):
        h = simulate_prescribed(m, law, T_END, integrator_options={"rho_inf": rho})
        print(f"   rho_inf = {rho:3.1f}   amplitude error {100 * (amplitude(h) / ref - 1):+8.4f} %")


def torque_table(repeats, quick):
    print(f"\n=== 4. Torque-driven, tau = tau0 sin(2 pi t / 10 s) for t <= 10 s, 0-{T_END:g} s, J_oh = {HUB_INERTIA:g} kg m^2, "
          f"a = 0, dt = {DEFAULT_DT_TORQUE:g} s ===")
    print(f"{'model':>9} {'tau0':>5} {'wall':>8} {'py-loop':>8} {'Newton/step':>11} {'peak|w2|[m]':>12}  status")
    for disc in paper_models():
        m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(inertia=HUB_INERTIA), disc)
        for tau0 in (1.0, 10.0, 50.0):
            try:
                t, h = timed(lambda: simulate_torque(m, SineTorquePulse(tau0, 10.0), T_END), repeats)
                t_py = timed(lambda: python_loop(lambda: simulate_torque(m, SineTorquePulse(tau0, 10.0), T_END)),
                             1 if quick else repeats)[0]
                status = h.status
            except hb.SimulationDiverged as exc:
                t, t_py, h, status = np.nan, np.nan, exc.partial, exc.partial.status
            print(f"{disc.label:>9} {tau0:5g} {t:7.3f}s {t_py:7.3f}s {h.stats.get('newton_iterations_mean', np.nan):11.2f} "
                  f"{np.abs(h.tip_w2).max():12.5f}  {status[:60]}")
    if quick:
        return
    m = hb.HubBeamModel(hb.paper_beam(), hb.Hub(inertia=HUB_INERTIA), hb.FEM(10))
    law = SineTorquePulse(10.0, 10.0)
    ref = simulate_torque(m, law, T_END, dt=REF_DT, save_every=4)
    t_ga, h_ga = timed(lambda: simulate_torque(m, law, T_END), repeats)
    t_r, h_r = timed(lambda: simulate_torque(m, law, T_END, integrator="radau",
                                             integrator_options={"rtol": 1e-6, "atol": 1e-6}), 1)
    pk = np.abs(ref.tip_w2).max()
    print(f"FEM-10, tau0 = 10: generalized-alpha {t_ga:.3f} s (peak |w2| error {100 * (np.abs(h_ga.tip_w2).max() / pk - 1):+.4f} %), "
          f"Radau(rtol=1e-6) {t_r:.3f} s (error {100 * (np.abs(h_r.tip_w2).max() / pk - 1):+.4f} %): {t_r / t_ga:.1f}x")


def main():
    args = ARGS or argparse.Namespace(quick=True, blas_threads=0, repeats=1)
    print(f"hubbeam {hb.__version__}; numpy {np.__version__}; BLAS threads: "
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'library default')}; methods: {', '.join(hb.available_methods())}")
    print(f"compiling / loading the step loops: {warm_up():.2f} s (once per process; compiled once per install); "
          f"then 1 s of warm-up runs")
    t0 = time.perf_counter()
    spinup_table(args.repeats, args.quick)
    if not args.quick:
        step_sweep(args.repeats)
        rho_sweep()
    torque_table(args.repeats, args.quick)
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
