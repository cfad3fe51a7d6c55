"""Sweep specification: what is studied, which model quantities vary, and how they are sampled.

A sweep is the Cartesian product of a grid (``vary``: every combination of the listed axes) and a
seeded Monte Carlo sample (``samples`` draws of the ``uncertain`` quantities). Each element is a
*task*: one continuation study on one perturbed model. Tasks are plain dicts (JSON-able, cheap to
ship to a Dask worker) and carry a content key, the SHA-256 of their inputs, so a rerun recognises
what is already finished whatever order it was computed in.

Spec file (JSON, or TOML with the same keys)::

    {
      "schema": "b1ctrl-sweep/1",
      "config": "C2", "law": "scas-c0", "cp": "alpha_com",
      "cp_range_deg": [-10, 20], "envelope_deg": [-10, 20], "ds_max": 0.1, "periodic": false,
      "samples": 48, "seed": 1,
      "vary": [{"name": "stiffness", "start": 0.4, "stop": 1.0, "count": 13}],
      "uncertain": [
        {"name": "CM_alpha", "target": "rigid:CM_alpha", "kind": "scale",
         "dist": {"type": "normal", "mean": 1.0, "std": 0.05}},
        {"name": "CM0_hi", "target": "rigid:CM0", "kind": "offset",
         "dist": {"type": "uniform", "low": -0.005, "high": 0.005},
         "alpha_bump_deg": {"center": 15.0, "width": 3.0}}
      ]
    }

Targets are listed in :mod:`b1ctrl.sweep.perturb`. ``kind`` is ``"scale"`` (the value multiplies
the nominal quantity) or ``"offset"`` (the value is added, in the quantity's SI unit).
Distributions: ``uniform`` (low, high), ``normal`` (mean, std), ``truncnorm`` (mean, std, low,
high).
"""
from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from b1ctrl.errors import InputError, finite_number
from b1ctrl.sweep.perturb import check_target

__all__ = ["SPEC_SCHEMA", "GridAxis", "Perturbation", "SweepSpec", "load_spec", "parse_vary", "task_key"]

SPEC_SCHEMA = "b1ctrl-sweep/1"
_DISTS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "truncnorm": ("mean", "std", "low", "high")}
_CONFIGS = ("C0", "C1", "C2")
_LAWS = ("scas-c0", "scas-c1")


_num = finite_number  # the package's one finite-number check


@dataclass(frozen=True)
class Perturbation:
    """One uncertain model quantity with its distribution.

    Attributes
    ----------
    name : str
        Label; the sampled value is the results column ``p_<name>``.
    target : str
        What is perturbed (see :mod:`b1ctrl.sweep.perturb`), e.g. ``"rigid:CM_alpha"``.
    kind : {"scale", "offset"}
        Multiplicative factor or additive offset (SI unit of the quantity).
    dist : dict
        ``{"type": "uniform"|"normal"|"truncnorm", ...parameters}``.
    alpha_bump_deg : tuple of (center, width) or None
        Rigid tables only: the perturbation is weighted by ``exp(-((alpha - center) / width)^2 / 2)``
        at the table breakpoints, deg, so it is local in alpha yet smooth and the splines stay smooth.
    """

    name: str
    target: str
    kind: str = "scale"
    dist: dict = field(default_factory=dict)
    alpha_bump_deg: tuple | None = None

    def sample(self, rng, n):
        """``n`` draws from the distribution with the generator ``rng``."""
        d = self.dist
        t = d["type"]
        if t == "uniform":
            return rng.uniform(d["low"], d["high"], n)
        if t == "normal":
            return rng.normal(d["mean"], d["std"], n)
        # truncated normal by inversion of the CDF on the truncated interval: one uniform draw per sample
        from scipy.stats import norm

        a = norm.cdf((d["low"] - d["mean"]) / d["std"])
        b = norm.cdf((d["high"] - d["mean"]) / d["std"])
        return d["mean"] + d["std"] * norm.ppf(a + (b - a) * rng.uniform(0.0, 1.0, n))

    def nominal(self):
        """The unperturbed value (1 for a scale, 0 for an offset)."""
        return 1.0 if self.kind == "scale" else 0.0


@dataclass(frozen=True)
class GridAxis:
    """One grid axis: ``count`` values from ``start`` to ``stop`` (inclusive) of one target.

    ``name == "stiffness"`` is the factor on the C1 modal frequencies (as ``b1ctrl.aircraft(stiffness=k)``);
    any other name is a target of :mod:`b1ctrl.sweep.perturb`, with ``kind`` scale or offset.
    """

    name: str
    start: float
    stop: float
    count: int
    target: str = ""
    kind: str = "scale"

    def values(self):
        """The grid values (``numpy.linspace``)."""
        return np.linspace(self.start, self.stop, self.count)


def parse_vary(text):
    """Parse a command-line ``NAME=START:STOP:COUNT`` into a :class:`GridAxis`.

    Parameters
    ----------
    text : str
        ``stiffness=0.4:1.0:13`` or ``rigid:CM_alpha=0.9:1.1:5`` (a scale factor on the target).

    Returns
    -------
    GridAxis

    Examples
    --------
    >>> parse_vary("stiffness=0.4:1.0:4").values().tolist()
    [0.4, 0.6, 0.8, 1.0]
    """
    if "=" not in text:
        raise InputError(f"--vary {text!r}: expected NAME=START:STOP:COUNT, e.g. stiffness=0.4:1.0:13")
    name, _, rng = text.rpartition("=")
    parts = rng.split(":")
    if len(parts) != 3 or not name:
        raise InputError(f"--vary {text!r}: expected NAME=START:STOP:COUNT, e.g. stiffness=0.4:1.0:13")
    return _axis({"name": name, "start": parts[0], "stop": parts[1], "count": parts[2]}, "--vary")


def _axis(d, where):
    if not isinstance(d, dict) or "name" not in d:
        raise InputError(f"{where}: each grid axis needs 'name', 'start', 'stop', 'count'")
    name = str(d["name"])
    try:
        count = int(str(d.get("count", "")).strip())
    except ValueError:
        raise InputError(f"{where} {name}: count must be an integer >= 1, got {d.get('count')!r}") from None
    if count < 1:
        raise InputError(f"{where} {name}: count must be >= 1, got {count}")
    start = _num(f"{where} {name} start", d.get("start"))
    stop = _num(f"{where} {name} stop", d.get("stop"))
    kind = str(d.get("kind", "scale"))
    target = "stiffness" if name == "stiffness" else str(d.get("target", name))
    if target != "stiffness":
        check_target(target, kind, where=f"{where} {name}")
    elif start <= 0 or stop <= 0:
        raise InputError(f"{where} stiffness: the factor on the C1 frequencies must be positive")
    return GridAxis(name, start, stop, count, target, kind)


def _perturbation(d, where):
    if not isinstance(d, dict) or "name" not in d or "target" not in d:
        raise InputError(f"{where}: each uncertain entry needs 'name', 'target', 'kind', 'dist'")
    name, target, kind = str(d["name"]), str(d["target"]), str(d.get("kind", "scale"))
    check_target(target, kind, where=f"{where} {name}")
    dist = d.get("dist")
    if not isinstance(dist, dict) or dist.get("type") not in _DISTS:
        raise InputError(f"{where} {name}: 'dist' must be an object with type one of {', '.join(_DISTS)}")
    clean = {"type": dist["type"]}
    for k in _DISTS[dist["type"]]:
        if k not in dist:
            raise InputError(f"{where} {name}: a {dist['type']} distribution needs {', '.join(_DISTS[dist['type']])}")
        clean[k] = _num(f"{where} {name} dist.{k}", dist[k])
    if "std" in clean and clean["std"] <= 0:
        raise InputError(f"{where} {name}: std must be positive")
    if "low" in clean and not clean["low"] < clean["high"]:
        raise InputError(f"{where} {name}: low must be below high")
    if dist["type"] == "truncnorm" and not clean["low"] <= clean["mean"] <= clean["high"]:
        raise InputError(f"{where} {name}: the truncnorm mean must lie between low and high")
    bump = d.get("alpha_bump_deg")
    if bump is not None:
        if not target.startswith("rigid:"):
            raise InputError(f"{where} {name}: alpha_bump_deg applies to rigid table targets only")
        if not isinstance(bump, dict) or "center" not in bump or "width" not in bump:
            raise InputError(f"{where} {name}: alpha_bump_deg must be {{'center': deg, 'width': deg}}")
        bump = (_num(f"{where} {name} center", bump["center"]), _num(f"{where} {name} width", bump["width"]))
        if bump[1] <= 0:
            raise InputError(f"{where} {name}: alpha_bump_deg width must be positive")
    return Perturbation(name, target, kind, clean, bump)


@dataclass
class SweepSpec:
    """A sweep: the study of each task and the grid / Monte Carlo sample of model perturbations.

    Attributes
    ----------
    config : {"C0", "C1", "C2"}
        Flown configuration (a ``stiffness`` axis replaces its frequencies by factor x C1's).
    law : str or None
        ``"scas-c0"`` or ``"scas-c1"`` (continuation in alpha_com); None: open loop in delta_sht.
        The law's gains are designed on the *nominal* design model: the sweep asks how robust the
        nominal design is to the plant being off.
    cp : {"alpha_com", "delta_sht"}
        Continuation parameter.
    cp_range_deg : (float, float)
        Continuation window, deg.
    envelope_deg : (float, float)
        A Hopf point counts as "inside the envelope" when its equilibrium alpha lies here, deg.
    ds_max : float
        Largest continuation step (arclength, SI); 0.1 reproduces the Hopf points of the paper
        study to 1e-4 deg at a tenth of its cost.
    periodic : bool
        Also continue the periodic branch from every Hopf point (records periodic folds).
    samples, seed : int
        Monte Carlo draws of ``uncertain`` and the seed of ``numpy.random.default_rng``.
    vary : list of GridAxis
    uncertain : list of Perturbation
    margin : bool
        Also continue the first Hopf point in (cp, stiffness factor) and record the flexibility
        margin (largest factor with a Hopf point inside the envelope).
    data : str or None
        Data directory (default: the bundled B-1-like data).
    """

    config: str = "C2"
    law: str | None = "scas-c0"
    cp: str = "alpha_com"
    cp_range_deg: tuple = (-10.0, 20.0)
    envelope_deg: tuple = (-10.0, 20.0)
    ds_max: float = 0.1
    periodic: bool = False
    samples: int = 0
    seed: int = 1
    vary: list = field(default_factory=list)
    uncertain: list = field(default_factory=list)
    margin: bool = False
    data: str | None = None

    def __post_init__(self):
        self.config = str(self.config).upper()
        if self.config not in _CONFIGS:
            raise InputError(f"unknown configuration {self.config!r}; choose one of C0, C1, C2")
        if self.law is not None:
            self.law = str(self.law).lower()
            if self.law not in _LAWS:
                raise InputError(f"unknown law {self.law!r}; choose scas-c0 or scas-c1")
        if self.cp not in ("alpha_com", "delta_sht"):
            raise InputError(f"continuation parameter must be alpha_com or delta_sht, got {self.cp!r}")
        if (self.law is None) != (self.cp == "delta_sht"):
            raise InputError("alpha_com needs a law (--law), the open loop (no law) continues in delta_sht")
        for nm in ("cp_range_deg", "envelope_deg"):
            v = getattr(self, nm)
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise InputError(f"{nm} must be two numbers [low, high]")
            v = (_num(nm, v[0]), _num(nm, v[1]))
            if not v[0] < v[1]:
                raise InputError(f"{nm}: low ({v[0]:g}) must be below high ({v[1]:g})")
            setattr(self, nm, v)
        self.ds_max = _num("ds_max", self.ds_max)
        if self.ds_max <= 0:
            raise InputError("ds_max must be positive")
        for nm in ("samples", "seed"):
            v = getattr(self, nm)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise InputError(f"{nm} must be a non-negative integer, got {v!r}")
            setattr(self, nm, int(v))
        self.vary = [a if isinstance(a, GridAxis) else _axis(a, "vary") for a in self.vary]
        self.uncertain = [p if isinstance(p, Perturbation) else _perturbation(p, "uncertain") for p in self.uncertain]
        names = [a.name for a in self.vary] + [p.name for p in self.uncertain]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"parameter names must be unique; repeated: {', '.join(dup)}")
        if self.uncertain and self.samples == 0:
            raise InputError("uncertain quantities are given but samples is 0 (use --samples N)")
        if self.config == "C0" and any(a.name == "stiffness" for a in self.vary):
            raise InputError("a stiffness axis needs a flexible configuration (C1 or C2), not C0")
        if self.config == "C0" and self.law == "scas-c1":
            raise InputError("scas-c1 feeds back the elastic states; fly it on C1 or C2")
        if self.data is not None:
            self.data = str(self.data)

    # ------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d, where="spec"):
        """Build from a parsed spec file (unknown keys are refused, so a typo cannot pass silently).

        Parameters
        ----------
        d : dict
            Keys as in the module docstring.
        where : str
            Name of the source in error messages.
        """
        if not isinstance(d, dict):
            raise InputError(f"{where}: the spec must be an object")
        d = dict(d)
        schema = d.pop("schema", SPEC_SCHEMA)
        if schema != SPEC_SCHEMA:
            raise InputError(f"{where}: schema {schema!r} is not {SPEC_SCHEMA!r}")
        known = set(cls.__dataclass_fields__)
        extra = sorted(set(d) - known)
        if extra:
            raise InputError(f"{where}: unknown key(s) {', '.join(extra)} (known: {', '.join(sorted(known))})")
        return cls(**d)

    def to_dict(self):
        """JSON-able dict (the inverse of :meth:`from_dict`)."""
        d = asdict(self)
        d["cp_range_deg"], d["envelope_deg"] = list(self.cp_range_deg), list(self.envelope_deg)
        for p in d["uncertain"]:
            if p["alpha_bump_deg"] is None:
                del p["alpha_bump_deg"]
            else:
                p["alpha_bump_deg"] = {"center": p["alpha_bump_deg"][0], "width": p["alpha_bump_deg"][1]}
        return {"schema": SPEC_SCHEMA, **d}

    @property
    def parameter_names(self):
        """Names of the varied quantities, grid axes first (results columns ``p_<name>``)."""
        return [a.name for a in self.vary] + [p.name for p in self.uncertain]

    def tasks(self):
        """Every task of the sweep, in a fixed order (grid-major, then sample), with its content key.

        Returns
        -------
        list of dict
        """
        rng = np.random.default_rng(self.seed)
        # draws in a fixed order (one vector per quantity, in spec order) so a seed means one sample set
        draws = {p.name: p.sample(rng, self.samples) for p in self.uncertain}
        grid = list(itertools.product(*[a.values() for a in self.vary])) or [()]
        sample_ids = list(range(self.samples)) if self.samples else [None]
        base = {"config": self.config, "law": self.law, "cp": self.cp, "cp_range_deg": list(self.cp_range_deg),
                "envelope_deg": list(self.envelope_deg), "ds_max": self.ds_max, "periodic": self.periodic,
                "margin": self.margin, "data": self.data}
        out = []
        for gi, gvals in enumerate(grid):
            for s in sample_ids:
                values, targets = {}, {}
                for a, v in zip(self.vary, gvals):
                    values[a.name] = float(v)
                    targets[a.name] = [a.target, a.kind, None]
                for p in self.uncertain:
                    values[p.name] = float(draws[p.name][s])
                    targets[p.name] = [p.target, p.kind, list(p.alpha_bump_deg) if p.alpha_bump_deg else None]
                t = {**base, "values": values, "targets": targets, "grid_index": gi, "sample": s,
                     "seed": self.seed if s is not None else None}
                t["key"] = task_key(t)
                t["index"] = len(out)
                out.append(t)
        return out


def task_key(task):
    """Content key of a task: SHA-256 (first 16 hex digits) of its inputs, independent of dict order.

    Parameters
    ----------
    task : dict
        A task of :meth:`SweepSpec.tasks` (``index`` and ``key`` are not inputs and are ignored).

    Returns
    -------
    str
    """
    from b1ctrl.version import __version__

    inputs = {k: v for k, v in task.items() if k not in ("index", "key")}
    # the code version is an input: results of another b1ctrl version are recomputed, not reused
    text = json.dumps({"inputs": inputs, "b1ctrl": __version__}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def load_spec(path):
    """Read a spec file (``.json``, or ``.toml``) into a :class:`SweepSpec`.

    Parameters
    ----------
    path : path-like
        Spec file.

    Returns
    -------
    SweepSpec
    """
    path = Path(path)
    if path.suffix.lower() == ".toml":
        import tomllib

        try:
            d = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"{path}: file not found") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{path.name}: invalid TOML: {exc}") from None
    else:
        from b1ctrl.fileio import read_json

        d = read_json(path)
    return SweepSpec.from_dict(d, where=path.name)
