"""The uncertainty of a vehicle's inputs: distributions, the inputs they draw, and the sampling.

A vehicle file's ``uncertainty`` section (``docs/vehicle-config.md``) lists parameters, each a
field of the file (or one of the computed ``loads.*`` fields, core.perturbation) with a
distribution of its ``scale`` factor (dimensionless, nominal × factor) or its ``shift`` (in the
field's unit, nominal + offset). A parameter on a list draws one factor for the whole list (its
elements fully correlated, e.g. every EI of one tube), one for each element (``per_element``),
or one for the listed ``elements`` only; each drawn number is one *input* of the study.
``correlations`` correlate pairs of inputs (a Gaussian copula: the coefficient is that of the
underlying standard normals, so every input keeps its own distribution).

Sampling. Sample k of a study with seed S draws from its own generator, PCG64 seeded by
``SeedSequence(S, spawn_key=(k,))`` (the k-th child that ``SeedSequence(S).spawn`` gives): one
standard normal z_i per input, correlated by the Cholesky factor of the correlation matrix, then
mapped through each input's distribution (x = F⁻¹(Φ(z)), written out without the round trip
where a closed form exists). A sample's inputs therefore depend only on (S, k, the file), never
on which process draws it or in what order, and any one sample can be drawn again alone.

Every object validates itself on construction and raises ConfigError naming the field (the
``uncertainty.parameters[i]…`` path), the value and the rule, as the vehicle model does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from launchdiv_ros.core import limits, perturbation
from launchdiv_ros.core.errors import ConfigError
from launchdiv_ros.core.perturbation import SCALE, Target

FloatArray = NDArray[np.float64]

NORMAL, UNIFORM, LOGNORMAL = "normal", "uniform", "lognormal"
DISTRIBUTIONS = (NORMAL, UNIFORM, LOGNORMAL)
# The keys each distribution takes (docs/vehicle-config.md); low and high truncate a normal or a
# lognormal and bound a uniform.
DISTRIBUTION_KEYS: dict[str, tuple[str, ...]] = {
    NORMAL: ("distribution", "mean", "sigma", "low", "high"),
    UNIFORM: ("distribution", "low", "high"),
    LOGNORMAL: ("distribution", "median", "sigma", "low", "high"),
}
# A truncation must keep at least this probability of the distribution: below it the inverse CDF
# of the kept interval loses its digits (the bounds lie ~5σ out on the same side).
_MIN_KEPT_PROBABILITY = 1e-6


def _number(path: str, value: object) -> float:
    # the vehicle file's one rule for a number (finite, not a bool, not too large for a float)
    return limits.checked_number(path, value)


def _truncated_standard(z: FloatArray, a: float, b: float) -> FloatArray:
    """Map standard normals z onto the standard normal truncated to [a, b]: Φ⁻¹(Φ(a) + Φ(z)·
    (Φ(b) − Φ(a))), through the upper tail's mirror when a > 0 so no digit is lost near 1."""
    import scipy.special  # here, not at the top: every vehicle reader imports this module

    u = scipy.special.ndtr(z)
    if a > 0.0:
        upper = scipy.special.ndtr(-a)
        q = upper - u * (upper - scipy.special.ndtr(-b))
        values = -scipy.special.ndtri(q)
    else:
        lower = scipy.special.ndtr(a)
        values = scipy.special.ndtri(lower + u * (scipy.special.ndtr(b) - lower))
    return np.clip(values, a, b)


@dataclass(frozen=True)
class Distribution:
    """The distribution of one drawn number (a scale factor or a shift).

    ``kind`` normal (``mean``, ``sigma``), uniform (``low``, ``high``) or lognormal (``median``,
    ``sigma`` of ln x); ``low``/``high`` truncate a normal or a lognormal (None: unbounded).
    ``mode`` scale or shift sets the defaults (mean 1 for a scale, 0 for a shift; median 1) and
    the rule that a scale factor stays > 0. ``path`` (the section's key) and ``subject`` (the
    vehicle field) name it in messages.
    """

    kind: str
    mode: str = SCALE
    mean: float | None = None
    sigma: float | None = None
    median: float | None = None
    low: float | None = None
    high: float | None = None
    path: str = "distribution"
    subject: str = ""

    def __post_init__(self) -> None:
        about = f" ({self.mode} of {self.subject})" if self.subject else ""
        if self.kind not in DISTRIBUTIONS:
            raise ConfigError(f"{self.path}.distribution", self.kind,
                              f"must be one of {', '.join(DISTRIBUTIONS)}{about}")
        given = {k for k in ("mean", "sigma", "median", "low", "high")
                 if getattr(self, k) is not None}
        for key in sorted(given - set(DISTRIBUTION_KEYS[self.kind])):
            raise ConfigError(f"{self.path}.{key}", getattr(self, key),
                              f"is not a key of a {self.kind} distribution (it takes "
                              f"{', '.join(DISTRIBUTION_KEYS[self.kind][1:])}){about}")
        for key in given:
            object.__setattr__(self, key, _number(f"{self.path}.{key}", getattr(self, key)))
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ConfigError(f"{self.path}.high", self.high, f"must be > low ({self.low:g})"
                                                              f"{about}")
        getattr(self, f"_check_{self.kind}")(about)

    def _sigma(self, about: str) -> float:
        if self.sigma is None:
            raise ConfigError(f"{self.path}.sigma", "<missing>", f"is required{about}")
        if not self.sigma > 0.0:
            raise ConfigError(f"{self.path}.sigma", self.sigma, f"must be > 0{about}")
        return self.sigma

    def _check_normal(self, about: str) -> None:
        if self.mean is None:
            object.__setattr__(self, "mean", 1.0 if self.mode == SCALE else 0.0)
        sigma = self._sigma(about)
        self._check_kept(self.mean, sigma, about)
        if self.mode == SCALE and (self.low is None or self.low <= 0.0):
            floor = self.mean - limits.SCALE_NORMAL_MIN_SIGMAS * sigma
            if floor <= 0.0:
                raise ConfigError(
                    f"{self.path}.sigma", sigma,
                    f"a scale factor must stay > 0: mean − {limits.SCALE_NORMAL_MIN_SIGMAS:g}σ"
                    f" = {floor:g} (give a smaller sigma, low > 0 or a lognormal){about}")

    def _check_lognormal(self, about: str) -> None:
        if self.mode != SCALE:
            raise ConfigError(f"{self.path}.distribution", self.kind,
                              f"a lognormal draws a positive factor: use it for a scale, a "
                              f"normal or a uniform for a shift{about}")
        if self.median is None:
            object.__setattr__(self, "median", 1.0)
        if not self.median > 0.0:
            raise ConfigError(f"{self.path}.median", self.median, f"must be > 0{about}")
        sigma = self._sigma(about)
        limits.LOGNORMAL_SIGMA.check(f"{self.path}.sigma", sigma)
        for key in ("low", "high"):
            bound = getattr(self, key)
            if bound is not None and not bound > 0.0:
                raise ConfigError(f"{self.path}.{key}", bound,
                                  f"must be > 0 (a lognormal factor is positive){about}")
        self._check_kept(math.log(self.median), sigma, about, log=True)

    def _check_uniform(self, about: str) -> None:
        for key in ("low", "high"):
            if getattr(self, key) is None:
                raise ConfigError(f"{self.path}.{key}", "<missing>", f"is required{about}")
        if self.mode == SCALE and not self.low > 0.0:  # type: ignore[operator]
            raise ConfigError(f"{self.path}.low", self.low,
                              f"must be > 0 (a scale factor stays positive){about}")

    def _check_kept(self, centre: float, sigma: float, about: str, log: bool = False) -> None:
        if self.low is None and self.high is None:
            return
        import scipy.special

        a, b = self._standard_bounds(centre, sigma, log)
        if scipy.special.ndtr(b) - scipy.special.ndtr(a) < _MIN_KEPT_PROBABILITY and (
                scipy.special.ndtr(-a) - scipy.special.ndtr(-b) < _MIN_KEPT_PROBABILITY):
            raise ConfigError(f"{self.path}.low", self.low,
                              f"the truncation [low, high] keeps less than "
                              f"{_MIN_KEPT_PROBABILITY:g} of the distribution{about}")

    def _standard_bounds(self, centre: float, sigma: float, log: bool) -> tuple[float, float]:
        def standard(bound: float | None, default: float) -> float:
            if bound is None:
                return default
            return ((math.log(bound) if log else bound) - centre) / sigma

        return standard(self.low, -math.inf), standard(self.high, math.inf)

    @property
    def truncated(self) -> bool:
        return self.kind != UNIFORM and (self.low is not None or self.high is not None)

    def from_standard_normal(self, z: FloatArray) -> FloatArray:
        """The values of this distribution at the standard normals ``z`` (x = F⁻¹(Φ(z)))."""
        import scipy.special

        z = np.asarray(z, dtype=float)
        if self.kind == UNIFORM:
            return self.low + (self.high - self.low) * scipy.special.ndtr(z)  # type: ignore[operator]
        log = self.kind == LOGNORMAL
        centre = math.log(self.median) if log else self.mean  # type: ignore[arg-type]
        sigma = float(self.sigma)  # type: ignore[arg-type]
        standard = _truncated_standard(z, *self._standard_bounds(centre, sigma, log)) \
            if self.truncated else z
        values = centre + sigma * standard
        return np.exp(values) if log else values

    def document(self) -> dict[str, Any]:
        """The distribution as the JSON documents give it (keys of the vehicle file)."""
        keys = DISTRIBUTION_KEYS[self.kind][1:]
        return {"distribution": self.kind,
                **{k: getattr(self, k) for k in keys if getattr(self, k) is not None}}


@dataclass(frozen=True)
class UncertainParameter:
    """One entry of ``uncertainty.parameters``: the vehicle ``field`` (dotted path) whose
    ``mode`` (scale or shift) is drawn from ``distribution``; on a list, one number for the whole
    list, one per element (``per_element``) or one for the listed ``elements`` only. ``name``
    labels its input(s) (default: the field, with the elements in brackets); ``index`` is its
    position in the list, for messages."""

    field: str
    mode: str
    distribution: Distribution
    per_element: bool = False
    elements: tuple[int, ...] | None = None
    name: str | None = None
    index: int = 0

    def __post_init__(self) -> None:
        path = f"uncertainty.parameters[{self.index}]"
        if not isinstance(self.field, str) or not self.field:
            raise ConfigError(f"{path}.field", self.field, "must be a dotted field of the "
                                                           "vehicle file")
        if self.mode not in perturbation.MODES:
            raise ConfigError(path, self.mode, "needs one of scale or shift")
        if not isinstance(self.per_element, bool):
            raise ConfigError(f"{path}.per_element", self.per_element, "must be true or false")
        if self.elements is not None:
            elements = self.elements
            if isinstance(elements, str | bytes) or not isinstance(elements, Sequence) or \
                    not elements:
                raise ConfigError(f"{path}.elements", elements, "must be a non-empty list of "
                                                                "indices")
            limits.check_count(f"{path}.elements", elements, limits.MAX_LISTED_ELEMENTS)
            checked = []
            for i, item in enumerate(elements):
                if isinstance(item, bool) or not isinstance(item, int) or item < 0:
                    raise ConfigError(f"{path}.elements[{i}]", item,
                                      "must be an index ≥ 0 of the list")
                checked.append(int(item))
            if len(set(checked)) != len(checked):
                raise ConfigError(f"{path}.elements", f"<{len(checked)} indices>",
                                  "must not repeat an index")
            object.__setattr__(self, "elements", tuple(checked))
        name = self.name
        if name is not None and (not isinstance(name, str) or not name.strip() or
                                 len(name) > limits.MAX_NAME_CHARS or not name.isprintable()):
            raise ConfigError(f"{path}.name", name,
                              f"must be a printable label of 1 to {limits.MAX_NAME_CHARS} "
                              "characters")


@dataclass(frozen=True)
class Correlation:
    """One entry of ``uncertainty.correlations``: the correlation ``coefficient`` (strictly
    between −1 and 1) of the standard normals behind the two inputs named in ``between``."""

    between: tuple[str, str]
    coefficient: float
    index: int = 0

    def __post_init__(self) -> None:
        path = f"uncertainty.correlations[{self.index}]"
        pair = self.between
        if isinstance(pair, str | bytes) or not isinstance(pair, Sequence) or len(pair) != 2 \
                or not all(isinstance(name, str) for name in pair):
            raise ConfigError(f"{path}.between", pair, "must be a list of two input names")
        if pair[0] == pair[1]:
            raise ConfigError(f"{path}.between", list(pair), "must name two different inputs")
        object.__setattr__(self, "between", (str(pair[0]), str(pair[1])))
        rho = _number(f"{path}.coefficient", self.coefficient)
        if not -1.0 < rho < 1.0:
            raise ConfigError(f"{path}.coefficient", rho,
                              "must be strictly between -1 and 1 (at ±1 the two are one input: "
                              "draw them as one parameter)")
        object.__setattr__(self, "coefficient", rho)


@dataclass(frozen=True)
class Input:
    """One drawn number of a sample: its ``name`` (a column of the sample table), the
    ``parameter`` (index in the section) it comes from, what it changes (``target``) and its
    ``distribution``."""

    name: str
    parameter: int
    target: Target
    distribution: Distribution

    @property
    def field(self) -> str:
        return self.target.path

    def document(self) -> dict[str, Any]:
        elements = self.target.elements
        return {"name": self.name, "field": self.field, "mode": self.target.mode,
                "elements": None if elements is None else list(elements),
                "stage": self.target.stage, **self.distribution.document()}


def _inputs_of(parameter: UncertainParameter, size: int | None) -> list[Input]:
    """The inputs one parameter draws; ``size``: the length of its list (None for a number)."""
    path = f"uncertainty.parameters[{parameter.index}]"
    if size is None and parameter.per_element:
        raise ConfigError(f"{path}.per_element", True, "applies to a list; "
                          f"{parameter.field} is one number")
    chosen = parameter.elements
    if chosen is not None and size is not None:
        for i, element in enumerate(chosen):
            if element >= size:
                raise ConfigError(f"{path}.elements[{i}]", element,
                                  f"must be < {size} (the length of {parameter.field})")
    base = parameter.name
    if parameter.per_element:
        indices = chosen if chosen is not None else tuple(range(size or 0))
        stem = base or parameter.field
        return [Input(f"{stem}[{i}]", parameter.index,
                      perturbation.target(parameter.field, parameter.mode, (i,)),
                      parameter.distribution) for i in indices]
    if base is None:
        base = parameter.field if chosen is None else \
            f"{parameter.field}[{','.join(str(i) for i in chosen)}]"
    return [Input(base, parameter.index,
                  perturbation.target(parameter.field, parameter.mode, chosen),
                  parameter.distribution)]


@dataclass(frozen=True, eq=False)
class UncertaintyModel:
    """A validated ``uncertainty`` section and the file it perturbs.

    Attributes:
        parameters, correlations: the section's entries.
        nominal: the vehicle file's mapping without the section: what every sample perturbs
            (a sample's vehicle is rebuilt from it by the same reader, core.io).
        inputs: every drawn number of a sample, in the order of the parameters (derived).
        correlated: indices of the inputs that take part in a correlation (derived), and
        cholesky: the Cholesky factor of their correlation matrix (None without correlations).
    """

    parameters: tuple[UncertainParameter, ...]
    correlations: tuple[Correlation, ...] = ()
    nominal: Mapping[str, Any] = field(default_factory=dict)
    inputs: tuple[Input, ...] = field(init=False, default=())
    correlated: tuple[int, ...] = field(init=False, default=())
    cholesky: FloatArray | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        if not self.parameters:
            raise ConfigError("uncertainty.parameters", "<empty>", "needs at least one parameter")
        limits.check_count("uncertainty.parameters", self.parameters,
                           limits.MAX_UNCERTAIN_PARAMETERS, "parameters")
        limits.check_count("uncertainty.correlations", self.correlations,
                           limits.MAX_CORRELATIONS, "correlations")
        listed = sum(len(p.elements or ()) for p in self.parameters)
        if listed > limits.MAX_LISTED_ELEMENTS:
            raise ConfigError("uncertainty.parameters", f"<{listed} elements listed>",
                              f"list at most {limits.MAX_LISTED_ELEMENTS} elements over the "
                              "section")
        inputs: list[Input] = []
        owner: dict[str, int] = {}
        for parameter in self.parameters:
            path = f"uncertainty.parameters[{parameter.index}]"
            elements = parameter.elements
            size = perturbation.check_target(
                f"{path}.field", parameter.field, parameter.mode, self.nominal,
                elements if elements is not None else (() if parameter.per_element else None))
            for drawn in _inputs_of(parameter, size):
                if drawn.name in owner:
                    raise ConfigError(f"{path}.name", drawn.name,
                                      f"is already the name of an input of "
                                      f"uncertainty.parameters[{owner[drawn.name]}]; give this "
                                      "one a name")
                owner[drawn.name] = parameter.index
                inputs.append(drawn)
            if len(inputs) > limits.MAX_UNCERTAIN_INPUTS:
                raise ConfigError("uncertainty.parameters", f"<{len(inputs)} inputs>",
                                  f"draw at most {limits.MAX_UNCERTAIN_INPUTS} numbers a sample")
        object.__setattr__(self, "inputs", tuple(inputs))
        self._correlate({drawn.name: i for i, drawn in enumerate(inputs)})

    def _correlate(self, position: dict[str, int]) -> None:
        if not self.correlations:
            return
        pairs: dict[tuple[int, int], int] = {}
        for correlation in self.correlations:
            path = f"uncertainty.correlations[{correlation.index}].between"
            for name in correlation.between:
                if name not in position:
                    raise ConfigError(path, name, "is not the name of an input (a field, "
                                                  "field[i] of a per_element list, or a name)")
            i, j = sorted(position[name] for name in correlation.between)
            if (i, j) in pairs:
                raise ConfigError(path, list(correlation.between),
                                  f"repeats uncertainty.correlations[{pairs[i, j]}]")
            pairs[i, j] = correlation.index
        members = sorted({k for pair in pairs for k in pair})
        local = {k: n for n, k in enumerate(members)}
        matrix = np.eye(len(members))
        for correlation in self.correlations:
            i, j = (local[position[name]] for name in correlation.between)
            matrix[i, j] = matrix[j, i] = correlation.coefficient
        try:
            factor = np.linalg.cholesky(matrix)
        except np.linalg.LinAlgError:
            smallest = float(np.min(np.linalg.eigvalsh(matrix)))
            raise ConfigError("uncertainty.correlations", f"<{len(self.correlations)} pairs>",
                              f"the correlation matrix of the inputs is not positive definite "
                              f"(smallest eigenvalue {smallest:.3g}): the coefficients "
                              "contradict each other") from None
        factor.setflags(write=False)
        object.__setattr__(self, "correlated", tuple(members))
        object.__setattr__(self, "cholesky", factor)

    @property
    def names(self) -> tuple[str, ...]:
        """The inputs' names, the sample table's input columns."""
        return tuple(drawn.name for drawn in self.inputs)

    @property
    def stages(self) -> frozenset[str]:
        """The stages (core.perturbation.STAGES) some input changes."""
        return frozenset(drawn.target.stage for drawn in self.inputs)

    def standard_normals(self, seed: int, index: int) -> FloatArray:
        """The correlated standard normals behind sample ``index`` of the study ``seed``."""
        generator = np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(int(seed), spawn_key=(int(index),))))
        z = generator.standard_normal(len(self.inputs))
        if self.cholesky is not None:
            members = np.asarray(self.correlated)
            # An explicit sum, not a BLAS product: the same digits whatever the BLAS threads.
            z[members] = np.sum(self.cholesky * z[members][None, :], axis=1)
        return z

    def draw(self, seed: int, index: int) -> FloatArray:
        """The inputs of sample ``index`` of the study ``seed`` (in the order of ``inputs``):
        scale factors (dimensionless) and shifts (in their field's unit)."""
        z = self.standard_normals(seed, index)
        return np.array([float(drawn.distribution.from_standard_normal(z[i]))
                         for i, drawn in enumerate(self.inputs)])

    def changes(self, values: Sequence[float]) -> list[tuple[Target, float]]:
        """The drawn ``values`` paired with what each changes (core.perturbation)."""
        return [(drawn.target, float(value)) for drawn, value in zip(self.inputs, values,
                                                                       strict=True)]

    def document(self) -> list[dict[str, Any]]:
        """Every input as the JSON documents list them."""
        return [drawn.document() for drawn in self.inputs]


def check_seed(value: object, path: str = "--seed") -> int:
    """A study seed: an integer in [0, limits.MAX_SEED] (ConfigError naming ``path``)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(path, value, "must be an integer")
    if not 0 <= value <= limits.MAX_SEED:  # compared as integers: 2^63 − 1 is no float
        raise ConfigError(path, value, f"must be in [0, {limits.MAX_SEED}]")
    return int(value)
