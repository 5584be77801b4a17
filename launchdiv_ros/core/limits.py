"""Every numeric bound a launchdiv input must respect, in one place.

The vehicle model, ``launchdiv validate``, the CLI options, the nodes' parameter descriptors and
``launchdiv run``'s up-front checks all read these objects, so a value one of them accepts is
never refused later by another (a graph must not start and then fail mid-run). The Mach range of
each aerodynamic method is not here: every method declares its own
(:mod:`launchdiv_ros.core.aero.methods`); :data:`MACH` only bounds what any method could accept.

Why each bound exists is said beside it. SI units throughout.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from launchdiv_ros.core.errors import ConfigError


@dataclass(frozen=True)
class Bound:
    """A closed interval [low, high] (``low_open``: (low, high]) with its unit, for one quantity."""

    low: float
    high: float
    unit: str = ""
    low_open: bool = False

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        return above and value <= self.high

    @property
    def rule(self) -> str:
        """The rule as a user reads it, e.g. ``must be in [1e-06, 1e+09] N``."""
        opening = "(" if self.low_open else "["
        unit = f" {self.unit}" if self.unit else ""
        return f"must be in {opening}{self.low:g}, {self.high:g}]{unit}"

    def check(self, field: str, value: object) -> float:
        """``value`` as a float when it is a finite number inside the bound; else ConfigError
        naming ``field``, the value and the rule (integers too large for a float included)."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(field, value, "must be a number")
        try:
            number = float(value)
        except OverflowError:  # ConfigError shows such an integer by its digit count
            raise ConfigError(field, value, self.rule) from None
        if not math.isfinite(number):
            raise ConfigError(field, value, "must be finite")
        if not self.contains(number):
            raise ConfigError(field, number, self.rule)
        return number

    @property
    def as_tuple(self) -> tuple[float, float]:
        """(low, high), the form rclpy's parameter descriptors take."""
        return (self.low, self.high)


# λ = q∞·A_ref. 1e9 N is q∞ = 10 MPa (Mach 10 at sea level) on 100 m², beyond any launcher; past
# it the response only overflows in floating point. The smallest λ is a positive floor, not zero:
# λ_ref = 5e-324 would give a margin of inf.
LAMBDA_N = Bound(1e-6, 1e9, "N")
REFERENCE_LAMBDA_N = LAMBDA_N
# The sharp-edged gust angle: the linear theory is a small-angle theory. Above ALPHA_WARN_DEG a
# value is accepted with a warning; zero is refused separately (no gust, no response).
ALPHA_DEG = Bound(-20.0, 20.0, "deg")
ALPHA_WARN_DEG = 10.0
# Time stepping. Δt below 0.1 µs resolves nothing a lumped beam of ≤ MAX_STATIONS stations has
# (its highest mode is far slower) and only multiplies the step count.
TIME_STEP_S = Bound(1e-7, 1.0, "s")
# These bound the times actually used, whether the vehicle file gives them or `auto` derives them
# from the first elastic period (core.timing): 100 s is a first bending period of 90 s, softer
# than any airframe that flies.
END_TIME_S = Bound(1e-7, 100.0, "s")
COMPARE_TIME_S = Bound(0.0, 100.0, "s", low_open=True)
# The speed of sound that turns the flight Mach number into the speed U∞ of the aerodynamic
# damping (the plunge term ẏ/U∞). 50 m/s is below any atmosphere a vehicle flies in (Titan's
# surface is about 190 m/s, Mars's 240 m/s, Earth's coldest air 270 m/s); 2000 m/s is above
# hydrogen at room temperature (1300 m/s). Past either the number is a unit mistake.
SPEED_OF_SOUND_M_S = Bound(50.0, 2000.0, "m/s")
# Every response keeps its (steps × stations) history in memory, and the graph streams each step.
MAX_TIME_STEPS = 1_000_000
# Graph pacing: 0 = as fast as possible, 1 = wall clock.
REAL_TIME_FACTOR = Bound(0.0, 1000.0)
# The monitor's silence limit before a run is reported STALE.
STALE_TIMEOUT_S = Bound(0.01, 3600.0, "s")
# The free-stream Mach number any method might take; each method narrows it to its own range.
MACH = Bound(0.0, 10.0)
# A λ sweep is one gust response per value; 10,000 responses is hours of graph time already.
MAX_LAMBDA_VALUES = 10_000
# The graph streams (steps + 1) × runs samples of `stations` doubles each; the recorder writes
# them all. 1e8 doubles is 0.8 GB of payload in the bag.
MAX_STREAMED_VALUES = 100_000_000


def check_streamed_values(steps: int, runs: int, stations: int) -> None:
    """Refuse a sweep whose stream (samples × stations) exceeds MAX_STREAMED_VALUES."""
    total = (int(steps) + 1) * int(runs) * int(stations)
    if total > MAX_STREAMED_VALUES:
        raise ConfigError(
            "analysis", f"<{steps + 1} samples × {runs} runs × {stations} stations>",
            f"streams {total:.3g} values; at most {MAX_STREAMED_VALUES:.0e} (raise time_step, "
            "shorten end_time or sweep fewer λ)")


def check_step_count(time_step: float, end_time: float, field: str = "analysis.time_step"
                     ) -> int:
    """The number of steps to ``end_time`` (s) at ``time_step`` (s), as the stepper counts them
    (core.response.step_count); ConfigError past MAX_TIME_STEPS."""
    if end_time / time_step > MAX_TIME_STEPS + 1:
        raise ConfigError(field, time_step,
                          f"gives {end_time / time_step:.3g} steps to end_time = {end_time:g} s; "
                          f"at most {MAX_TIME_STEPS:.0e} (the history is held in memory)")
    from launchdiv_ros.core.response import step_count

    steps = step_count(time_step, end_time)
    if steps > MAX_TIME_STEPS:
        raise ConfigError(field, time_step,
                          f"gives {steps} steps to end_time = {end_time:g} s; at most "
                          f"{MAX_TIME_STEPS:.0e} (the history is held in memory)")
    return steps


def check_sweep(values: dict[str, object], stations: int | None = None) -> None:
    """Every rule of a graph sweep, on the response node's parameter names (the values the node
    would run with): ``lambda_values`` (N), ``alpha_deg`` (deg), ``time_step``, ``end_time``,
    ``compare_time`` (s), ``reference_lambda`` (N), ``method``, ``real_time_factor``; with
    ``stations``, the size of the stream too. ConfigError naming the parameter and the rule."""
    from launchdiv_ros.core.response import METHODS

    raw = values["lambda_values"]
    # rclpy hands a double-array parameter set over the parameter service as array('d'), one
    # set from Python as a list: any sequence of numbers is the list; a lone value is one λ.
    is_sequence = isinstance(raw, Sequence) and not isinstance(raw, str | bytes)
    lambdas = list(raw) if is_sequence else [raw]
    if not lambdas:
        raise ConfigError("lambda_values", "<empty>", "needs at least one λ (N)")
    if len(lambdas) > MAX_LAMBDA_VALUES:
        raise ConfigError("lambda_values", f"<{len(lambdas)} values>",
                          f"at most {MAX_LAMBDA_VALUES} λ values")
    checked = [LAMBDA_N.check(f"lambda_values[{i}]", v) for i, v in enumerate(lambdas)]
    if len(set(checked)) != len(checked):
        raise ConfigError("lambda_values", f"<{len(checked) - len(set(checked))} repeated>",
                          "must not repeat a λ")
    alpha = ALPHA_DEG.check("alpha_deg", values["alpha_deg"])
    if alpha == 0.0:
        raise ConfigError("alpha_deg", 0.0, "must be non-zero (the gust incidence drives the "
                                            "response)")
    dt = TIME_STEP_S.check("time_step", values["time_step"])
    end = END_TIME_S.check("end_time", values["end_time"])
    compare = COMPARE_TIME_S.check("compare_time", values["compare_time"])
    if dt > end:
        raise ConfigError("time_step", dt, f"must be ≤ end_time ({end:g} s)")
    if compare > end:
        raise ConfigError("compare_time", compare, f"must be ≤ end_time ({end:g} s)")
    steps = check_step_count(dt, end, "time_step")
    REFERENCE_LAMBDA_N.check("reference_lambda", values["reference_lambda"])
    REAL_TIME_FACTOR.check("real_time_factor", values["real_time_factor"])
    if values["method"] not in METHODS:
        raise ConfigError("method", values["method"], f"must be one of {', '.join(METHODS)}")
    if stations is not None:
        check_streamed_values(steps, len(checked), stations)


# --- the vehicle file ---------------------------------------------------------------------------
# The largest vehicle the bounds below allow (2,000 stations, a 10,000-value λ list, 201
# profile points) is about 200 kB of YAML; 1 MiB leaves room for comments. The loader reads at
# most this many bytes plus one, so /dev/zero or a 10 GB file costs nothing.
MAX_VEHICLE_FILE_BYTES = 1 << 20
# No field needs more: a number is at most ~25 characters, a name MAX_NAME_CHARS. It also keeps
# every integer far inside Python's int-to-string digit limit (4,300 digits).
MAX_YAML_SCALAR_CHARS = 256
# The deepest field of a vehicle (geometry.sections[i].length) is 4 levels down; YAML nested
# deeper than this is not a vehicle, and the YAML composer recurses once per level.
MAX_YAML_DEPTH = 16
# A stations list longer than this is refused before any value is converted. The TMM is O(N) per
# frequency trial (0.5 s for 9 modes of 2,000 stations), but `launchdiv modes --check` solves
# the dense 2N × 2N finite-element eigenproblem (10 s at 2,000 stations, O(N³)), and the graph
# streams N doubles per time step. 2,000 lumps is 100 times the paper's model.
MAX_STATIONS = 2000
# Each section adds at least one ring of panels per shoulder: 50 sections keep the finest mesh
# preset below ~10,000 panels (the dense panel solve is O(panels²) in memory). A launcher has a
# handful of sections (nose, transitions, boat-tail).
MAX_SECTIONS = 50
# Every profile point is a mesh station: 201 points make 8,000 panels at the finest preset,
# and a smooth validation body needs ~40.
MAX_PROFILE_POINTS = 201
# The burn schedule (propulsion.schedule) tabulates the propellant fraction against time: a
# thrust curve of a RASP motor file has a few dozen points, and 1,000 resolve any burn to a
# thousandth of its length.
MAX_BURN_SCHEDULE_POINTS = 1000
# Each α-study angle is one more run in the graph and one more whole λ sweep in `launchdiv
# divergence`; the paper studies three.
MAX_ALPHA_STUDY_VALUES = 10
# Fin-stabilised rockets fly 3, 4, 6 or 8 fins (1 or 2 in the pitch plane for validation
# cases). Each fin adds its own panels (chordwise × spanwise × 2) and splits the body ring at its
# root: with 8 fins the finest mesh preset is already at 9,200 panels (7,120 with 4).
FIN_COUNT = Bound(1, 8)
# The uncertainty section (core.uncertainty, launchdiv montecarlo). Parameters listed: each is
# a few lines of the file, and a study of a hundred uncertain quantities is already one no
# review can read.
MAX_UNCERTAIN_PARAMETERS = 100
# Drawn inputs of one sample (a per_element parameter adds one per element): each is a column
# of the sample table and a line of the sensitivity ranking. Per-element masses, inertias and
# rigidities of the largest structure are about 3 × MAX_STATIONS.
MAX_UNCERTAIN_INPUTS = 3 * MAX_STATIONS + MAX_UNCERTAIN_PARAMETERS
# List indices named in `elements` over the whole section: the EI and the masses of one tube of
# the largest structure, drawn together.
MAX_LISTED_ELEMENTS = 2 * MAX_STATIONS
# Pairwise correlations of one section: each is an entry of the inputs' correlation matrix.
MAX_CORRELATIONS = 200
# The expanded size of the YAML document (every scalar, list and mapping, an alias counted as
# many times as it is used): the largest vehicle the bounds above allow, plus room for the keys.
# A document past it (a YAML alias bomb expands to 10⁹ nodes from 1 kB) is refused while it is
# parsed, before anything is built from it. The largest uncertainty section: 24 nodes a
# parameter (its keys, a distribution of five keys), every index it may list, 8 a correlation.
MAX_YAML_NODES = (6 * MAX_STATIONS + MAX_LAMBDA_VALUES + 2 * MAX_PROFILE_POINTS
                  + 5 * MAX_SECTIONS + MAX_ALPHA_STUDY_VALUES + 2 * MAX_BURN_SCHEDULE_POINTS
                  + 1000
                  + 24 * MAX_UNCERTAIN_PARAMETERS + MAX_LISTED_ELEMENTS + 8 * MAX_CORRELATIONS)
# The vehicle name becomes part of a folder name (runs/<UTC stamp>_<name>/): a short identifier
# of ASCII letters, digits, '_', '-' and '.', starting with a letter or a digit, is safe on every
# file system and in a shell (no '/', no NUL, no control character, no space).
MAX_NAME_CHARS = 64
NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]*"

# --- physical plausibility of a vehicle ---------------------------------------------------------
# Generous for any real launcher, from a paper-tube model rocket to a Saturn V, and tight enough
# that every product the solvers form (EI/L³, m ω², panel areas) stays far from overflow.
# 0.1 mm (thinner than any fin) to 1 km (ten times the longest launcher): every length and
# diameter, the body's overall length included. Below it the panel mesh of a metre-scale body
# degenerates; above it nothing flies.
LENGTH_M = Bound(1e-4, 1e3, "m")
# The fin tip's axial offset from the root leading edge, either way.
SWEEP_LENGTH_M = Bound(-1e3, 1e3, "m")
# A reference area between a (0.1 mm)² and a (1 km)² square.
AREA_M2 = Bound(1e-8, 1e6, "m²")
# One turn covers every orientation; past it the roll angle loses its precision modulo 360°.
ROLL_DEG = Bound(-360.0, 360.0, "deg")
# A paper-tube model rocket has EI ≈ 10 N·m², a Saturn V first stage (10 m, 1 cm aluminium
# skin) ≈ 3e11 N·m². With EI = 1e308 the transfer matrices overflow.
FLEXURAL_RIGIDITY_N_M2 = Bound(1e-3, 1e14, "N·m²")
# 1 mg to 10,000 t at one station (a whole Saturn V is 2,900 t).
STATION_MASS_KG = Bound(1e-6, 1e7, "kg")
# J = m (3 r² + l²)/12 of a 10,000 t, 10 m wide, 20 m long lump is 4e8 kg·m²; 0 removes the
# station's rotational degree of freedom.
ROTARY_INERTIA_KG_M2 = Bound(0.0, 1e10, "kg·m²")
# The spans' bending stiffnesses k_j = EI_j / l_j³ (N/m, l_j the span length) within this factor
# of each other. A real airframe varies EI by ~10× and its spans by ~10× (10⁴ in k); past 10⁸
# (an EI a hundred times another's on a span a hundred times shorter) the lowest elastic
# frequency falls below the floating-point resolution of the stiffness and the TMM cannot
# separate it from the rigid modes. Necessary, not sufficient: `launchdiv validate` also solves
# the modes.
MAX_SPAN_STIFFNESS_CONTRAST = 1e8


def check_count(field: str, values: object, most: int, what: str = "values") -> int:
    """The length of the list ``values`` when it is at most ``most``; ConfigError naming
    ``field`` otherwise. Called before any element is looked at."""
    count = len(values)  # type: ignore[arg-type]
    if count > most:
        raise ConfigError(field, f"<list of {count}>", f"at most {most} {what}")
    return count


def check_span_stiffness(x: object, rigidity: object, field: str = "structure.flexural_rigidity"
                         ) -> None:
    """Refuse spans whose bending stiffness EI/l³ (N/m; ``x`` station positions, m, increasing;
    ``rigidity`` EI per span, N·m²) spreads over more than MAX_SPAN_STIFFNESS_CONTRAST."""
    import numpy as np

    lengths = np.diff(np.asarray(x, dtype=float))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):  # l³ may underflow to 0
        stiffness = np.asarray(rigidity, dtype=float) / lengths**3
    if stiffness.size < 2:
        return
    soft, hard = int(np.argmin(stiffness)), int(np.argmax(stiffness))
    contrast = float(stiffness[hard] / stiffness[soft])
    if not contrast <= MAX_SPAN_STIFFNESS_CONTRAST:
        raise ConfigError(
            f"{field}[{soft}]", float(np.asarray(rigidity)[soft]),
            f"span {soft} (EI/l³ = {stiffness[soft]:.3g} N/m) is {contrast:.2g} times softer "
            f"than span {hard} ({stiffness[hard]:.3g} N/m); at most "
            f"{MAX_SPAN_STIFFNESS_CONTRAST:.0e} (the modes would be below floating-point "
            "resolution)")

# --- importing a vehicle (core/io/openrocket.py, core/io/rocketpy_rocket.py) ---------------------
# An elastic modulus from a materials table: 1 MPa (soft foam) to 1 TPa (diamond, the stiffest
# solid). Outside it the number is a unit mistake (GPa given as Pa, or the reverse).
ELASTIC_MODULUS_PA = Bound(1e6, 1e12, "Pa")
# A materials table lists a few dozen materials; this many entries is far more than any needs.
MAX_MATERIALS = 1000
# An OpenRocket file is a zip of XML (or the XML itself). A design with its saved simulations'
# flight data is a few MB; 64 MiB on disk and 256 MiB of XML once unpacked bound a zip bomb
# (a 1 kB archive can unpack to gigabytes) before it costs memory.
MAX_ORK_FILE_BYTES = 64 << 20
MAX_ORK_XML_BYTES = 256 << 20
# Components of one design (nose, tubes, fins, internals, masses): a large high-power rocket has
# about a hundred. The walk over them is recursive, one level per nesting.
MAX_ORK_COMPONENTS = 5000
MAX_ORK_DEPTH = 32

# --- the burning vehicle and its flight ------------------------------------------------------
# The burn time of a solid motor, from ignition (t = 0, lift-off) to burn-out: small boosters
# burn for a tenth of a second, the largest segmented motors for about two minutes (124 s).
# 1 ms to 1000 s covers every solid motor and refuses a burn time in ms or minutes by mistake.
BURN_TIME_S = Bound(1e-3, 1e3, "s")
# The propellant fraction: 1 full (the structure of the vehicle file), 0 burnt out.
PROPELLANT_FRACTION = Bound(0.0, 1.0)
# A trajectory file (time, altitude, Mach, dynamic pressure, propellant fraction): RocketPy's
# solution of a sounding rocket's ascent is a few thousand rows; 200,000 rows are an hour at
# 50 Hz. A longer file, or one past 32 MiB, is refused before its rows are converted.
MAX_TRAJECTORY_ROWS = 200_000
MAX_TRAJECTORY_FILE_BYTES = 32 << 20
# The flight time of a trajectory: an hour and more covers any sounding rocket (a 1,500 km
# apogee is reached after about ten minutes); past it the file is in ms by mistake.
TRAJECTORY_TIME_S = Bound(-1e3, 1e5, "s")
# Altitude above mean sea level: the Dead Sea shore is at −430 m; the highest sounding
# rockets reach about 1,500 km. Past these the column is in another unit.
ALTITUDE_M = Bound(-1e3, 1e7, "m")
# Dynamic pressure: 10 MPa is Mach 10 at sea level (the bound of λ on 100 m², LAMBDA_N, and of
# MACH); a negative q is not a pressure.
DYNAMIC_PRESSURE_PA = Bound(0.0, 1e7, "Pa")
# The flight speed of a trajectory row (optional column): Mach 10 at 2000 m/s of sound.
FLIGHT_SPEED_M_S = Bound(0.0, 2e4, "m/s")
# Flight times of an envelope: each costs a TMM solve (when its propellant state is new), the
# exact boundary and a scan of the slope criterion (about 0.1 s together on the sample); 2,000
# are a few minutes.
MAX_ENVELOPE_POINTS = 2000
# The spacing of the Mach grid the station loads are solved on and interpolated between. One
# panel solve per node (0.4 s on the sample at the default mesh); 0.01 resolves any Mach trend,
# 0.5 spans a whole subsonic range in two nodes.
MACH_GRID_STEP = Bound(0.01, 0.5)
# The envelope's margin threshold, λ_div/λ − 1 (a fraction): −1 is λ_div = 0, 1e6 far beyond
# any margin a vehicle flies with.
MARGIN_THRESHOLD = Bound(-1.0, 1e6)
# A motor file (RASP .eng): a thrust curve has tens of points; 64 kB and 10,000 points hold
# any real one.
MAX_MOTOR_FILE_BYTES = 64 << 10
MAX_THRUST_POINTS = 10_000
# Thrust of a motor file point: 0 (the last point) to 100 MN (the largest solid motor, about
# 16 MN, fits many times).
THRUST_N = Bound(0.0, 1e8, "N")
# A trajectory's propellant fraction may rise between rows by this much (a written file's
# round-off at 9 significant digits), no more: propellant only burns.
FRACTION_RISE_TOLERANCE = 1e-9
# launchdiv trajectory's launch site and rail (RocketPy's inputs the vehicle file does not hold):
# from the Dead Sea shore to the highest launch sites (about 4 km); a rail from a hand launcher
# to a tower; an inclination of at least 10° from the horizontal (lower is not a launch).
ELEVATION_M = Bound(-500.0, 6000.0, "m")
RAIL_LENGTH_M = Bound(0.1, 100.0, "m")
RAIL_INCLINATION_DEG = Bound(10.0, 90.0, "deg")
HEADING_DEG = Bound(0.0, 360.0, "deg")
LATITUDE_DEG = Bound(-90.0, 90.0, "deg")
# A drag curve file holds a few dozen points; 1 MiB holds any.
MAX_DRAG_CURVE_BYTES = 1 << 20
# The motor file's propellant may differ from the vehicle file's by this fraction before
# launchdiv trajectory warns that it flies the vehicle file's.
PROPELLANT_MISMATCH = 0.01

# --- Monte Carlo studies (core.uncertainty, launchdiv montecarlo) -------------------------------
# One study draws at most this many vehicles. At ~15 ms a structure-only sample that is four
# core-hours, and the sample table (a row of inputs and outputs each) about 0.3 GB.
MAX_MONTE_CARLO_SAMPLES = 1_000_000
# samples × inputs: every drawn number is held in memory and written to the table (0.8 GB).
MAX_STUDY_VALUES = 100_000_000
# The seed of numpy's SeedSequence: any non-negative integer is valid there; 2^63 − 1 keeps it
# an int64 in the sample table and an exact integer in every JSON reader of 64-bit integers.
MAX_SEED = 2**63 - 1
# A sample along a trajectory (launchdiv montecarlo --trajectory): about this many flight times
# (the characteristic times kept past it) and this many refinement evaluations unless told, and
# at most this many evaluations (core.montecarlo says why these defaults). Kept here, with the
# other rules of a study, so that the command's help needs no numerical import.
MONTE_CARLO_ENVELOPE_POINTS = 10
MONTE_CARLO_ENVELOPE_REFINE = 8
MAX_MONTE_CARLO_ENVELOPE_REFINE = 50
# A correlation coefficient of two inputs is strictly inside (−1, 1): at ±1 the two are one input
# (write one parameter, the elements of an array drawn together) and the matrix is singular.
# σ of ln(factor) of a lognormal scale: 1 is a factor e^±3 at 3σ already; past 3 (e^±9) the
# "uncertainty" is a unit mistake.
LOGNORMAL_SIGMA = Bound(0.0, 3.0, low_open=True)
# A scale factor must stay > 0 (a negative rigidity or mass is no vehicle): an unbounded normal is
# accepted when its mean lies this many σ above 0 (P(factor ≤ 0) = Φ(−6) ≈ 1e-9), otherwise it
# needs a truncation low > 0 (or a lognormal).
SCALE_NORMAL_MIN_SIGMAS = 6.0


def checked_number(path: str, value: object, *, integer: bool = False) -> float:
    """``value`` as a float: a finite int or float (a bool, a string or an integer too large
    for a float is refused, naming ``path``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if integer else "a number"
        raise ConfigError(path, value, f"must be {kind}")
    try:
        number = float(value)
    except OverflowError:
        raise ConfigError(path, value, "is too large for a float (|x| < 1.8e308)") from None
    if not math.isfinite(number):
        raise ConfigError(path, value, "must be finite")
    if integer and number != int(number):
        raise ConfigError(path, value, "must be an integer")
    return number
