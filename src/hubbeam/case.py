"""Case files: a study written down once in TOML, validated, and run again bit for bit.

A case has the tables below; every key is optional except ``[analysis] type`` (and the keys a
type requires: ``omega0`` for spinup, ``tau0`` and ``[hub] inertia`` for torque)::

    [beam]            # SI units; default: the paper's beam (Kane, Ryan & Banerjee 1987)
    L = 8.0           # m          S = 7.2968e-5  # m^2     I = 8.2189e-9  # m^4
    rho = 2766.7      # kg/m^3     E = 68.952e9   # Pa      E_factor = 1.0 # multiplies E
    [hub]
    inertia = 0.0     # kg m^2 (J_oh)        radius = 0.0   # m (a)
    [discretization]
    method = "fem"    # fem | amm | pim | rpim | nspim (every registered method)
    n = 10            # elements / modes / nodes; other keys are the method's options
    [model]
    coupling = "first-order"      # or "zero-order", or "exact" (ANCF elements: method fem, n elements)
    [analysis]
    type = "modes"    # modes | spinup | torque; the other keys depend on the type (ANALYSIS_KEYS)
    [integrator]      # spinup and torque only
    name = "generalized-alpha"    # | newmark | radau | bdf
    dt = 0.01         # s: the step (radau/bdf: the output spacing)
    rho_inf = 0.9     # generalized-alpha only;  beta = 0.25, gamma = 0.5: newmark only
    newton_rtol = 1e-9   # generalized-alpha / newmark: Newton's test (newton_atol = 1e-12,
                         # newton_max_iter = 12; used by the torque-driven and exact models)
    rtol = 1e-6       # radau/bdf only, with atol = 1e-9
    [output]
    plots = true      # PNG plots;  save_every = 1, window = [15.0, 20.0]: spinup and torque only

`Case.from_toml(path)` validates everything and raises `ParameterError` naming the file, the
table, the key and the allowed range; `Case.to_toml()` writes the case back, with every default
filled in, so the run it describes can be repeated exactly (``hubbeam run FILE``).
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .discretizations import available_methods, get_method, make_discretization
from .errors import ParameterError
from .model import ALL_COUPLINGS, make_model
from .params import KANE_BEAM, Beam, Hub
from .validation import check_keys, get_bool, get_int, get_number, get_number_list, get_str, suggest

__all__ = ["Case", "ANALYSIS_KEYS", "INTEGRATORS", "TABLES", "MAX_STEPS", "MAX_HISTORY_BYTES"]

TABLES = ("beam", "hub", "discretization", "model", "analysis", "integrator", "output")
BEAM_KEYS = ("L", "S", "I", "rho", "E", "E_factor")
INTEGRATORS = ("generalized-alpha", "newmark", "radau", "bdf")
#: integrators whose dt is only the output spacing (adaptive steps)
ADAPTIVE = ("radau", "bdf")
#: Newton's settings of the fixed-step integrators (generalized-alpha, newmark)
NEWTON_KEYS = ("newton_rtol", "newton_atol", "newton_max_iter")

#: per analysis type: its keys
ANALYSIS_KEYS = {
    "modes": ("gamma", "spin_speed", "modes"),
    "spinup": ("omega0", "ramp_time", "t_end", "deflection_limit"),
    "torque": ("tau0", "period", "t_end", "theta_dot0", "deflection_limit"),
}
#: the paper's dimensionless spin speeds (Tables 1-3), the default of a modes analysis
PAPER_GAMMA = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 20.0, 30.0]
#: element count of the exact (ANCF) model when [discretization] n is not given
EXACT_DEFAULT_ELEMENTS = 16

#: largest t_end / dt accepted (a guard against runs that would never finish)
MAX_STEPS = 20_000_000
#: largest memory the saved history may take (a guard against runs that would exhaust memory) [bytes]
MAX_HISTORY_BYTES = 4 * 2**30


def _defaults():
    """Defaults taken from the code that uses them, so a case file and the API always agree."""
    from .analyses.dynamics import DEFAULT_DT, DEFAULT_DT_TORQUE, DEFLECTION_LIMIT
    from .analyses.results import DEFAULT_WINDOW
    from .integrators import GeneralizedAlpha, Newmark, SolveIVP

    fields = GeneralizedAlpha.__dataclass_fields__
    return {
        "newmark": {k: Newmark.__dataclass_fields__[k].default for k in ("beta", "gamma")},
        "newton": {k: fields[k].default for k in NEWTON_KEYS},
        "dt": {"spinup": DEFAULT_DT, "torque": DEFAULT_DT_TORQUE},
        "deflection_limit": DEFLECTION_LIMIT,
        "window": list(DEFAULT_WINDOW),
        "rho_inf": GeneralizedAlpha.__dataclass_fields__["rho_inf"].default,
        "rtol": SolveIVP.__dataclass_fields__["rtol"].default,
        "atol": SolveIVP.__dataclass_fields__["atol"].default,
    }


@dataclass(frozen=True)
class Case:
    """A validated study: model, analysis and its settings.

    Build one with `from_toml` or `from_dict` (which validate); the constructor does not check.

    Attributes
    ----------
    beam : Beam
        With ``E_factor`` folded into E.
    hub : Hub
    method : str
        Registered discretisation name (``"fem"`` for the exact coupling).
    n : int
        Its size (elements, modes or nodes).
    options : dict
        The method's own options (only those given).
    coupling : str
        ``"first-order"``, ``"zero-order"`` or ``"exact"``.
    analysis : str
        ``"modes"``, ``"spinup"`` or ``"torque"``.
    params : dict
        The analysis' parameters with defaults filled in (None: not applicable).
    integrator : dict
        ``name``, ``dt`` [s] and the integrator's options (``rho_inf`` or ``beta``, ``gamma``, and
        Newton's ``newton_rtol``, ``newton_atol``, ``newton_max_iter``; or ``rtol`` and ``atol``),
        every default filled in (spinup and torque only; empty for modes).
    output : dict
        ``plots`` (bool), and for simulations ``save_every`` (int) and ``window`` ([t0, t1] s,
        the steady-state window of the summary).
    source : str
        Where the case came from (file name, or ``"command line"``).
    """

    beam: Beam
    hub: Hub
    method: str
    n: int
    options: dict = field(default_factory=dict)
    coupling: str = "first-order"
    analysis: str = "modes"
    params: dict = field(default_factory=dict)
    integrator: dict = field(default_factory=dict)
    output: dict = field(default_factory=lambda: {"plots": True})
    source: str = "<api>"

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_toml(cls, path: str | Path) -> "Case":
        """Read and validate a case file.

        Raises
        ------
        ParameterError
            Unreadable file, malformed TOML, or any invalid value (the message names the file,
            the table, the key and what is allowed).
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ParameterError(f"{path}: cannot read the case file ({exc.strerror or exc})") from None
        except UnicodeDecodeError:
            raise ParameterError(f"{path}: the case file is not UTF-8 text") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: malformed TOML: {exc}") from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> "Case":
        """Validate a case given as nested dicts (the TOML tables).

        Parameters
        ----------
        data : dict
            Table name → dict of keys (`TABLES`).
        source : str
            Where the case came from; every error message starts with it.

        Returns
        -------
        Case

        Raises
        ------
        ParameterError
            Unknown table or key (with a suggestion), wrong type, missing required value, value out
            of range, inconsistent combination, or a run too large (steps, memory).
        """
        if not isinstance(data, dict):
            raise ParameterError(f"{source}: a case is a set of tables ({', '.join(TABLES)}), got {type(data).__name__}")
        for name in data:
            if name not in TABLES:
                raise ParameterError(f"{source}: unknown table [{name}]{suggest(name, TABLES)}; the tables are: "
                                     f"{', '.join(TABLES)}")
        if "analysis" not in data:
            raise ParameterError(f"{source}: missing required table [analysis] (with type = "
                                 f"{' | '.join(repr(k) for k in ANALYSIS_KEYS)})")

        def table(name):
            t = data.get(name, {})
            if not isinstance(t, dict):
                raise ParameterError(f"{source} [{name}]: expected a table of key = value pairs, "
                                     f"got {t!r} ({type(t).__name__})")
            return t

        where = lambda t: f"{source} [{t}]"

        b = table("beam")
        check_keys(b, BEAM_KEYS, where("beam"))
        values = {k: get_number(b, k, where("beam"), getattr(KANE_BEAM, k), min=0, min_inclusive=False)
                  for k in BEAM_KEYS[:-1]}
        factor = get_number(b, "E_factor", where("beam"), 1.0, min=0, min_inclusive=False)
        values["E"] *= factor
        if not math.isfinite(values["E"]):
            raise ParameterError(f"{where('beam')} E * E_factor overflows ({b.get('E')!r} * {factor!r})")
        beam = Beam(**values)

        m = table("model")
        check_keys(m, ("coupling",), where("model"))
        coupling = get_str(m, "coupling", where("model"), "first-order", choices=ALL_COUPLINGS)

        a = table("analysis")
        w = where("analysis")
        every = list(dict.fromkeys(k for keys in ANALYSIS_KEYS.values() for k in keys))
        check_keys(a, ["type"] + every, w, required=("type",))
        kind = get_str(a, "type", w, required=True, choices=tuple(ANALYSIS_KEYS))
        for key in a:
            if key != "type" and key not in ANALYSIS_KEYS[kind]:
                owners = " or ".join(t for t, keys in ANALYSIS_KEYS.items() if key in keys)
                raise ParameterError(f"{w} {key} applies to analysis type {owners}, not to {kind!r}; "
                                     f"the keys of {kind!r} are: {', '.join(ANALYSIS_KEYS[kind])}")
        params = _analysis_params(kind, a, w, coupling)

        h = table("hub")
        w = where("hub")
        check_keys(h, ("inertia", "radius"), w)
        if kind == "torque" and "inertia" not in h:
            raise ParameterError(f"{w}: missing required key 'inertia' (hub moment of inertia J_oh [kg m^2], >= 0): "
                                 f"a torque analysis needs it, and the paper gives none "
                                 f"(examples/cases use 10 kg m^2)")
        hub = Hub(inertia=get_number(h, "inertia", w, 0.0, min=0), radius=get_number(h, "radius", w, 0.0, min=0))

        method, n, options = _discretization(table("discretization"), where("discretization"), coupling)
        integrator = _integrator(kind, table("integrator"), where("integrator"), params)
        output = _output(kind, table("output"), where("output"))
        case = cls(beam=beam, hub=hub, method=method, n=n, options=options, coupling=coupling,
                   analysis=kind, params=params, integrator=integrator, output=output, source=source)
        case._check_sizes()
        return case

    # ------------------------------------------------------------------ building and writing
    def discretization(self):
        """The discretisation this case names."""
        return make_discretization(self.method, self.n, **self.options)

    def build_model(self):
        """The model this case describes: a `HubBeamModel`, or an `ExactHubBeamModel` for ``"exact"``."""
        return make_model(self.beam, self.hub, self.discretization(), coupling=self.coupling)

    def coordinates(self) -> tuple[int, int]:
        """(na, nb): the model's axial-like and transverse-like coordinate counts, without building it."""
        if self.coupling == "exact":
            return 2 * self.n + 1, 2 * self.n
        import numpy as np

        shapes = self.discretization().shape_functions(np.array([0.0]), self.beam.L)
        return shapes[0].shape[1], shapes[2].shape[1]

    def _check_sizes(self) -> None:
        """Checks that need the model's size: modes requested, memory of the saved history."""
        na, nb = self.coordinates()
        label = f"{self.method.upper()}-{self.n}" if self.coupling != "exact" else f"ANCF-{self.n}"
        if self.analysis == "modes":
            limit = na + nb if self.coupling == "exact" else nb
            if self.params["modes"] > limit:
                what = "coordinates" if self.coupling == "exact" else "transverse coordinates"
                raise ParameterError(f"{self.source} [analysis] modes must be <= {limit} for {label} (its number "
                                     f"of {what}), got {self.params['modes']}")
            return
        rows = self.steps // self.output["save_every"] + 2
        n = na + nb + (1 if self.analysis == "torque" else 0)
        need = rows * (6 * n + 13) * 8      # the integrator's (4, n) rows + the history's y, ẏ and columns
        if need > MAX_HISTORY_BYTES:
            raise ParameterError(f"{self.source}: the saved history would need {need / 2**30:.3g} GiB "
                                 f"({rows} rows of {n} coordinates of {label}; at most "
                                 f"{MAX_HISTORY_BYTES / 2**30:g} GiB): raise [output] save_every or "
                                 f"[integrator] dt, or shorten [analysis] t_end")

    @property
    def steps(self) -> int:
        """Number of steps of a simulation (0 for modes): ⌈t_end / dt⌉."""
        if self.analysis == "modes":
            return 0
        return max(1, int(math.ceil(self.params["t_end"] / self.integrator["dt"] * (1 - 1e-12))))

    def to_dict(self) -> dict:
        """The case as TOML tables, every value explicit (E_factor folded into E)."""
        out = {
            "beam": {k: getattr(self.beam, k) for k in BEAM_KEYS[:-1]},
            "hub": {"inertia": self.hub.inertia, "radius": self.hub.radius},
            "discretization": {"method": self.method, "n": self.n, **self.options},
            "model": {"coupling": self.coupling},
            "analysis": {"type": self.analysis, **{k: v for k, v in self.params.items() if v is not None}},
        }
        if self.integrator:
            out["integrator"] = dict(self.integrator)
        out["output"] = dict(self.output)
        return out

    def to_toml(self) -> str:
        """TOML text that `from_toml` reads back to an equal case (floats are written exactly)."""
        import tomli_w

        from . import __version__

        head = [f"# hubbeam {__version__} case file (from {self.source}): run it with `hubbeam run FILE`", "#"]
        head += ["# " + line for line in textwrap.wrap(self.describe(), 96)]
        return "\n".join(head) + "\n\n" + tomli_w.dumps(self.to_dict())

    # ------------------------------------------------------------------ describing
    def describe(self) -> str:
        """One paragraph saying what the case computes, with which model and settings."""
        b, hub, p = self.beam, self.hub, self.params
        if self.coupling == "exact":
            model = (f"the geometrically exact model ({self.n} ANCF cable elements)")
        else:
            d = self.discretization()
            stiff = "dynamic stiffening kept" if self.coupling == "first-order" else "no dynamic stiffening"
            model = f"{d.label} ({d.title}, {self.n} {d.size_meaning}) with {self.coupling} coupling ({stiff})"
        beam = (f"beam L = {b.L:g} m, S = {b.S:g} m^2, I = {b.I:g} m^4, rho = {b.rho:g} kg/m^3, E = {b.E:g} Pa "
                f"(T = {b.time_scale:.4g} s)")
        hubtxt = f"hub J_oh = {hub.inertia:g} kg m^2, a = {hub.radius:g} m (delta = {hub.delta(b):g})"
        if self.analysis == "modes":
            if p.get("spin_speed") is not None:
                spins = f"{len(p['spin_speed'])} spin speeds from {min(p['spin_speed']):g} to {max(p['spin_speed']):g} rad/s"
            else:
                spins = f"{len(p['gamma'])} dimensionless spin speeds gamma from {min(p['gamma']):g} to {max(p['gamma']):g}"
            what = f"First {p['modes']} in-plane bending natural frequencies at {spins}"
            outs = "frequencies.csv" + (" and a Campbell diagram" if self.output["plots"] else "")
            run = ""
        else:
            if self.analysis == "spinup":
                what = (f"Prescribed spin-up (paper eq. 32) to Omega0 = {p['omega0']:g} rad/s over Ts = "
                        f"{p['ramp_time']:g} s, simulated to t_end = {p['t_end']:g} s")
            else:
                what = (f"Torque-driven hub (paper eq. 33): tau = {p['tau0']:g} N m * sin(2 pi t/T) for "
                        f"t <= T = {p['period']:g} s, then 0, from hub speed {p['theta_dot0']:g} rad/s, "
                        f"simulated to t_end = {p['t_end']:g} s")
            it = self.integrator
            opts = ", ".join(f"{k} = {v:g}" for k, v in it.items() if k not in ("name", "dt"))
            step = "output every" if it["name"] in ADAPTIVE else "dt ="
            save = self.output["save_every"]
            run = (f" with {it['name']}{f' ({opts})' if opts else ''}, {step} {it['dt']:g} s ({self.steps} steps"
                   f"{', every step saved' if save == 1 else f', every {save}th saved'})")
            w = self.output["window"]
            outs = (f"history.csv and summary.json (steady-state window {w[0]:g}-{w[1]:g} s)"
                    + (" and plots" if self.output["plots"] else ""))
        return (f"{what}{run}, of {model}; {beam}; {hubtxt}. Writes {outs}, with case.toml and manifest.json.")


# ---------------------------------------------------------------------------------------- tables
def _analysis_params(kind: str, a: dict, w: str, coupling: str) -> dict:
    if kind == "modes":
        gamma = get_number_list(a, "gamma", w)
        spin = get_number_list(a, "spin_speed", w)
        if gamma is not None and spin is not None:
            raise ParameterError(f"{w}: give gamma (dimensionless) or spin_speed (rad/s), not both")
        if gamma is None and spin is None:
            gamma = list(PAPER_GAMMA)
        return {"gamma": gamma, "spin_speed": spin, "modes": get_int(a, "modes", w, 3, min=1, max=1000)}
    dflt = _defaults()
    if coupling == "exact" and "deflection_limit" in a:
        raise ParameterError(f"{w} deflection_limit does not apply to the exact coupling (its runs have no "
                             f"deflection bound); remove it")
    limit = None if coupling == "exact" else get_number(a, "deflection_limit", w, dflt["deflection_limit"], min=0,
                                                        min_inclusive=False)
    if kind == "spinup":
        return {"omega0": get_number(a, "omega0", w, required=True),
                "ramp_time": get_number(a, "ramp_time", w, 15.0, min=0, min_inclusive=False),
                "t_end": get_number(a, "t_end", w, 20.0, min=0, min_inclusive=False),
                "deflection_limit": limit}
    return {"tau0": get_number(a, "tau0", w, required=True),
            "period": get_number(a, "period", w, 10.0, min=0, min_inclusive=False),
            "t_end": get_number(a, "t_end", w, 20.0, min=0, min_inclusive=False),
            "theta_dot0": get_number(a, "theta_dot0", w, 0.0),
            "deflection_limit": limit}


def _discretization(d: dict, w: str, coupling: str):
    method = get_str(d, "method", w, "fem", choices=available_methods())
    dcls = get_method(method)
    fields = {f.name: f for f in dataclasses.fields(dcls) if f.name != "n"}
    for key in d:
        owners = [m for m in available_methods() if m != method and key in get_method(m).__dataclass_fields__]
        if key not in fields and key not in ("method", "n") and owners:
            raise ParameterError(f"{w} {key} is an option of {', '.join(owners)}, not of method {method!r}; the "
                                 f"options of {method!r} are: {', '.join(fields) or 'none'}")
    check_keys(d, ["method", "n"] + list(fields), w)
    if coupling == "exact":
        if method != "fem":
            raise ParameterError(f"{w} method must be 'fem' with [model] coupling = 'exact' (the exact model uses its "
                                 f"own ANCF cable elements; n = their count), got {method!r}")
        extra = sorted(set(d) - {"method", "n"})
        if extra:
            raise ParameterError(f"{w} {extra[0]} does not apply to the exact coupling (ANCF cable elements); "
                                 f"give only method and n")
        return method, get_int(d, "n", w, EXACT_DEFAULT_ELEMENTS, min=1, max=2000), {}
    n = get_int(d, "n", w, dcls.__dataclass_fields__["n"].default, min=dcls.min_size, max=dcls.max_size)
    options = {}
    for name, f in fields.items():
        if name not in d:
            continue
        kind = type(f.default) if f.default is not dataclasses.MISSING else float
        if kind is bool:
            options[name] = get_bool(d, name, w)
        elif kind is int:
            options[name] = get_int(d, name, w)
        elif kind is float:
            options[name] = get_number(d, name, w)
        else:
            options[name] = get_str(d, name, w, choices=f.metadata.get("choices"))
    try:
        make_discretization(method, n, **options)
    except ParameterError as exc:
        raise ParameterError(f"{w}: {exc}") from None
    return method, n, options


def _integrator(kind: str, integ: dict, w: str, params: dict) -> dict:
    if kind == "modes":
        if integ:
            raise ParameterError(f"{w}: a modes analysis integrates nothing; remove the [integrator] table")
        return {}
    dflt = _defaults()
    check_keys(integ, ("name", "dt", "rho_inf", "beta", "gamma", "rtol", "atol") + NEWTON_KEYS, w)
    name = get_str(integ, "name", w, "generalized-alpha", choices=INTEGRATORS)
    dt = get_number(integ, "dt", w, dflt["dt"][kind], min=0, min_inclusive=False)
    out = {"name": name, "dt": dt}
    if name == "generalized-alpha":
        out["rho_inf"] = get_number(integ, "rho_inf", w, dflt["rho_inf"], min=0, max=1)
    elif "rho_inf" in integ:
        raise ParameterError(f"{w} rho_inf applies to the generalized-alpha integrator only, not to {name!r}")
    if name == "newmark":
        out["beta"] = get_number(integ, "beta", w, dflt["newmark"]["beta"], min=0, max=0.5, min_inclusive=False)
        out["gamma"] = get_number(integ, "gamma", w, dflt["newmark"]["gamma"], min=0.5, max=1)
    else:
        for key in ("beta", "gamma"):
            if key in integ:
                raise ParameterError(f"{w} {key} applies to the newmark integrator only, not to {name!r}")
    if name in ADAPTIVE:
        for key in NEWTON_KEYS:
            if key in integ:
                raise ParameterError(f"{w} {key} applies to the fixed-step integrators (generalized-alpha, newmark) "
                                     f"only, not to {name!r}")
    else:
        newton = dflt["newton"]
        out["newton_rtol"] = get_number(integ, "newton_rtol", w, newton["newton_rtol"], min=0, max=0.1,
                                        min_inclusive=False)
        out["newton_atol"] = get_number(integ, "newton_atol", w, newton["newton_atol"], min=0, min_inclusive=False)
        out["newton_max_iter"] = get_int(integ, "newton_max_iter", w, newton["newton_max_iter"], min=1, max=100)
    if name in ADAPTIVE:
        out["rtol"] = get_number(integ, "rtol", w, dflt["rtol"], min=0, max=0.1, min_inclusive=False)
        out["atol"] = get_number(integ, "atol", w, dflt["atol"], min=0, min_inclusive=False)
    else:
        for key in ("rtol", "atol"):
            if key in integ:
                raise ParameterError(f"{w} {key} applies to the adaptive integrators (radau, bdf) only, "
                                     f"not to {name!r}")
    t_end = params["t_end"]
    if dt > t_end * (1 + 1e-12):
        raise ParameterError(f"{w} dt = {dt:g} s must be <= the run's length ([analysis] t_end = {t_end:g} s)")
    if t_end / dt > MAX_STEPS:
        raise ParameterError(f"{w} dt = {dt:g} s gives {t_end / dt:.3g} steps over t_end = {t_end:g} s; "
                             f"at most {MAX_STEPS:g}: choose dt >= {t_end / MAX_STEPS:.3g} s")
    return out


def _output(kind: str, o: dict, w: str) -> dict:
    if kind == "modes":
        for key in ("save_every", "window"):
            if key in o:
                raise ParameterError(f"{w} {key} applies to the spinup and torque analyses only, not to 'modes'")
        check_keys(o, ("plots",), w)
        return {"plots": get_bool(o, "plots", w, True)}
    check_keys(o, ("plots", "save_every", "window"), w)
    window = get_number_list(o, "window", w, _defaults()["window"], min=0)
    if len(window) != 2 or not window[1] > window[0]:
        raise ParameterError(f"{w} window must be [t0, t1] with 0 <= t0 < t1 [s], got {o.get('window')!r}")
    return {"plots": get_bool(o, "plots", w, True),
            "save_every": get_int(o, "save_every", w, 1, min=1, max=MAX_STEPS),
            "window": window}
