"""The noise model of the simulated detector: what a real open-vocabulary detector gets wrong.

The simulated detector (:mod:`consistnav_bt.stack.perception.simulated`) reads pybullet's
segmentation, which is ground truth, and then degrades it with the knobs of
:class:`NoiseModel` so that the executive faces the failure modes that real zero-shot
ObjectNav stacks report (VLFM, ApexNav, and their reproductions):

misses
    A detector misses objects, more often far away, when little of the object is visible
    and when it is cut by the image border or hidden behind something nearer. Per frame an
    object is detected with probability
    ``(1 - miss_rate) * f_dist * f_area * f_vis`` (see :meth:`NoiseModel.detect_probability`):
    ``f_dist`` falls linearly from 1 at ``near_range`` to ``1 - far_miss`` at ``far_range``,
    ``f_area`` rises from 0 at ``min_area_frac`` to 1 at ``full_area_frac`` of the image, and
    ``f_vis = 1 - occlusion_miss * occlusion`` (times ``1 - truncation_miss`` if the mask
    touches the image border). So a large, near, unoccluded object is missed exactly
    ``miss_rate`` of the time.
look-alike confusions
    Open-vocabulary detectors label a sofa a bed, an armchair a sofa, a picture a TV, a
    decorative plant a plant. Within each group of :data:`~consistnav_bt.task.LOOKALIKE_GROUPS` an object is labelled
    as another member with total probability ``confusion_rate`` (spread evenly), unless a
    row of ``confusions`` gives the probabilities explicitly. The confusion is drawn per
    frame and per instance, so a distractor keeps getting mislabelled now and then, as a
    real detector does on a persistent look-alike.
false positives
    With probability ``false_positive_rate`` per frame the detector hallucinates the target
    category on some patch of the image (instance id -1), with a low-to-medium score.
confidence
    ``score = score_max * exp(-score_decay * max(0, d - near_range)) * sqrt(f_area)
    * (1 - occlusion_score * occlusion) [* truncation_score] + N(0, score_noise)``,
    clipped to [0.01, 1]; a confused label is scored ``confusion_score`` times that.
ITM-like score
    A stand-in for BLIP-2 image-text matching against the target prompt: per detection,
    ``N(itm_target | itm_lookalike | itm_other, itm_noise)`` by how the *true* category
    relates to the target, times ``sqrt(f_area)``, clipped to [0, 1]. Higher for the true
    target but noisy, and look-alikes score in between, so ITM helps but does not settle a
    confusion (the paper's tau_itm = 0.12 sits between ``itm_other`` and ``itm_lookalike``).

view-consistent errors (:mod:`consistnav_bt.stack.perception.consistent`; all off by default)
    A real detector fails *consistently*: the same armchair seen from the same side is
    "sofa" every time. ``correlation`` is the share of frames in which an instance's label is
    not drawn afresh but is the one drawn once per episode for its *(view sector, distance
    band)*: ``view_sectors`` sectors of the direction it is seen from and bands
    ``distance_band_m`` wide (both with a per-instance phase). The persistent label is drawn
    from the same confusion row, so the confusion *rate* is unchanged; what changes is that
    counting frames no longer averages it away. 0 is the independent model, draw for draw; 1
    is fully persistent; in between, ``1 - correlation`` of the frames flicker to a fresh draw.
    ``itm_instance_noise`` is the std of an ITM offset drawn once per instance per episode
    (on top of ``itm_noise`` per frame), so a look-alike may out-score the target all
    episode. ``fp_anchors_per_room`` places (Poisson) persistent false positives on the walls
    of each room and on the floor in front of them, each with a stable label (the target or
    one of its look-alikes) and score, firing with probability ``fp_anchor_fire`` when seen
    within ``fp_anchor_fov_deg`` of its facing direction, from at most ``fp_anchor_range``,
    and not hidden, as a box ``fp_anchor_size`` metres a side. With any of them on, the
    whole-frame ITM is computed from the frame's detections only.

The defaults are calibrated and frozen (see :class:`NoiseModel`): moved from first guesses
towards real open-vocabulary detector behaviour, never tuned for an executive, until the
non-executive baseline on the val suite met DESIGN.md's window (SR 0.45-0.75, look-alike /
false-positive stops >= 1/3 of its failures); the record is in docs/results.md. Every
knob is settable from a suite's ``perception:`` mapping through
:meth:`NoiseModel.from_mapping`, which rejects unknown knobs and bad values in one line.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, Mapping, NamedTuple

from consistnav_bt.errors import InputError
from consistnav_bt.task import CATEGORIES, lookalike_group


class NoiseConfigError(InputError):
    """A bad ``perception:`` knob: unknown name or a value out of range, in one line."""

    def __init__(self, message: str, file: str | None = None):
        super().__init__(message, file=file, code="perception")


@dataclass(frozen=True)
class Knob:
    """One knob of :class:`NoiseModel`: its inclusive range and what it means.

    ``low``/``high`` None mean unbounded; ``kind`` is ``"number"``, ``"integer"`` (a
    whole number in the range), ``"confusions"`` (the ``{true: {label: p}}`` rows) or
    ``"choice"`` (one of ``choices``). The default is the :class:`NoiseModel` field's.
    """

    name: str
    low: float | None
    high: float | None
    meaning: str
    kind: str = "number"
    choices: tuple[str, ...] = ()


#: Every knob a suite's ``perception:`` may set, in :class:`NoiseModel`'s field order: the
#: one table :meth:`NoiseModel.problem`, :func:`knob_problems`, the suite checks and
#: docs/stack.md's table follow.
KNOBS: dict[str, Knob] = {k.name: k for k in (
    Knob("miss_rate", 0.0, 1.0, "per-frame miss probability of a clear, near, large object"),
    Knob("near_range", 0.0, None, "m; recall and score are flat up to here"),
    Knob("far_range", 0.0, None, "m; where the distance factor bottoms out"),
    Knob("far_miss", 0.0, 1.0, "extra miss share at far_range"),
    Knob("min_area_frac", 0.0, 1.0, "visible-area share of the image below which nothing is detected"),
    Knob("full_area_frac", 0.0, 1.0, "visible-area share at which recall saturates"),
    Knob("occlusion_miss", 0.0, 1.0, "miss share added by full occlusion"),
    Knob("truncation_miss", 0.0, 1.0, "miss share added when the mask touches the border"),
    Knob("confusion_rate", 0.0, 1.0, "P(labelled as another member of its look-alike group)"),
    Knob("confusion_score", 0.0, 1.0, "score multiplier of a confused label"),
    Knob("confusions", None, None, "explicit rows {true: {label: p}} overriding confusion_rate",
         kind="confusions"),
    Knob("false_positive_rate", 0.0, 1.0, "per-frame probability of a hallucinated target"),
    Knob("fp_score_min", 0.0, 1.0, "lowest false-positive score"),
    Knob("fp_score_max", 0.0, 1.0, "highest false-positive score"),
    Knob("score_max", 0.0, 1.0, "score of a perfect view"),
    Knob("score_decay", 0.0, None, "per metre beyond near_range (exponential)"),
    Knob("score_noise", 0.0, 1.0, "std of per-frame score noise"),
    Knob("occlusion_score", 0.0, 1.0, "score share lost at full occlusion"),
    Knob("truncation_score", 0.0, 1.0, "score multiplier when truncated"),
    Knob("itm_target", 0.0, 1.0, "mean ITM of the true target"),
    Knob("itm_lookalike", 0.0, 1.0, "mean ITM of a look-alike of the target"),
    Knob("itm_other", 0.0, 1.0, "mean ITM of anything else (and of false positives)"),
    Knob("itm_noise", 0.0, 1.0, "std of ITM noise"),
    Knob("frame_itm_background", 0.0, 1.0, "whole-frame ITM with nothing relevant in view"),
    Knob("correlation", 0.0, 1.0, "share of frames whose label is the persistent one of the "
         "instance's (view sector, distance band); 0 = independent per frame"),
    Knob("view_sectors", 1, 64, "sectors of view direction around an instance (persistent labels)",
         kind="integer"),
    Knob("distance_band_m", 0.1, None, "m; width of a distance band (persistent labels)"),
    Knob("itm_instance_noise", 0.0, 1.0, "std of a per-instance ITM offset drawn once per episode"),
    Knob("fp_anchors_per_room", 0.0, 10.0, "expected number of persistent false-positive places per room"),
    Knob("fp_anchor_fov_deg", 0.0, 360.0, "degrees; the view directions an anchor fires from"),
    Knob("fp_anchor_range", 0.0, None, "m; the farthest an anchor fires from"),
    Knob("fp_anchor_fire", 0.0, 1.0, "per-frame probability that an anchor in view fires"),
    Knob("fp_anchor_size", 0.05, 2.0, "m; side of an anchor's box"),
    Knob("detector", None, None, "simulated: segmentation + the knobs above; learned: the shipped "
         "torch detector and verifier (docs/perception.md), which ignores the knobs above",
         kind="choice", choices=("simulated", "learned")),
)}

#: Pairs of knobs that must be ordered: ``(lower, upper, strictly)``.
ORDERED_KNOBS: tuple[tuple[str, str, bool], ...] = (
    ("near_range", "far_range", True),
    ("min_area_frac", "full_area_frac", True),
    ("fp_score_min", "fp_score_max", False),
)

class Problem(NamedTuple):
    """One problem of a ``perception:`` mapping: where it is and what it is.

    ``path`` is the keys under ``perception:`` (``("miss_rate",)``); ``at_key`` says the
    problem is the key itself (an unknown name), not its value.
    """

    path: tuple
    message: str
    at_key: bool = False


def knob_problems(mapping: Any, base: "NoiseModel | None" = None) -> list[Problem]:
    """Every problem of a ``perception:`` mapping over ``base`` (default the defaults).

    Each item is a :class:`Problem`: ``path`` the keys under ``perception:`` it is at
    (``("miss_rate",)``, ``("confusions", "sofa", "bed")``), the message, and whether it is
    about the key (an unknown name) or the value. Every knob is checked on its
    own; an ordering (``far_range > near_range``) only when both of its knobs are valid, at
    the knob the mapping sets.

    >>> [p.message for p in knob_problems({"miss_ratez": 0.1, "miss_rate": 5})]
    ["perception: unknown knob 'miss_ratez'; did you mean 'miss_rate'?", 'perception.miss_rate: 5 is above the maximum 1.0']
    """
    if not isinstance(mapping, Mapping):
        return [Problem((), f"perception: expected a mapping of knobs, got {mapping!r}")]
    out: list[Problem] = []
    for key in mapping:
        if key not in KNOBS:
            out.append(Problem((key,), f"perception: unknown knob {key!r}{_suggest(str(key), KNOBS)}",
                               at_key=True))
    values = {f.name: getattr(base, f.name) for f in fields(NoiseModel)} if base is not None \
        else {name: _DEFAULTS[name] for name in KNOBS}
    values.update({k: v for k, v in mapping.items() if k in KNOBS})
    return out + _value_problems(values, written=set(mapping))


def _value_problems(values: Mapping[str, Any], written: set) -> list[Problem]:
    out: list[Problem] = []
    bad: set[str] = set()
    for name, knob in KNOBS.items():
        found = _confusion_problems(values[name]) if knob.kind == "confusions" \
            else _choice_problems(name, values[name], knob) if knob.kind == "choice" \
            else _number_problems(name, values[name], knob)
        if found:
            bad.add(name)
            out += found
    for lower, upper, strictly in ORDERED_KNOBS:
        if lower in bad or upper in bad:
            continue
        lo, hi = values[lower], values[upper]
        if (hi <= lo) if strictly else (hi < lo):
            at = lower if lower in written and upper not in written else upper
            relation = "greater than" if strictly else "at least"
            out.append(Problem((at,), f"perception.{upper}: {hi!r} must be {relation} {lower} {lo!r}"))
    return out


def _number_problems(name: str, value: Any, knob: Knob) -> list[Problem]:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return [Problem((name,), f"perception.{name}: expected a number, got {value!r}")]
    if knob.kind == "integer" and not isinstance(value, int):
        return [Problem((name,), f"perception.{name}: expected a whole number, got {value!r}")]
    if not math.isfinite(value):
        return [Problem((name,), f"perception.{name}: {value!r} is not a finite number")]
    if knob.low is not None and value < knob.low:
        return [Problem((name,), f"perception.{name}: {value!r} is below the minimum {knob.low}")]
    if knob.high is not None and value > knob.high:
        return [Problem((name,), f"perception.{name}: {value!r} is above the maximum {knob.high}")]
    return []


def _choice_problems(name: str, value: Any, knob: Knob) -> list[Problem]:
    if value in knob.choices:
        return []
    return [Problem((name,), f"perception.{name}: {value!r} is not one of "
                             f"{', '.join(knob.choices)}{_suggest(str(value), knob.choices)}")]


def _confusion_problems(confusions: Any) -> list[Problem]:
    if not isinstance(confusions, Mapping):
        return [Problem(("confusions",), f"perception.confusions: expected a mapping {{true: {{label: p}}}}, "
                                  f"got {confusions!r}")]
    out: list[Problem] = []
    for true, row in confusions.items():
        where, path = f"perception.confusions.{true}", ("confusions", true)
        if true not in CATEGORIES:
            out.append(Problem(path, f"{where}: unknown category{_suggest(str(true), CATEGORIES)}",
                               at_key=True))
            continue
        if not isinstance(row, Mapping):
            out.append(Problem(path, f"{where}: expected a mapping {{label: p}}, got {row!r}"))
            continue
        row_ok = True
        for label, p in row.items():
            if label not in CATEGORIES:
                out.append(Problem(path + (label,), f"{where}.{label}: unknown category"
                                                    f"{_suggest(str(label), CATEGORIES)}", at_key=True))
                row_ok = False
            elif isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
                out.append(Problem(path + (label,), f"{where}.{label}: expected a probability in "
                                                    f"[0, 1], got {p!r}"))
                row_ok = False
        if row_ok and sum(row.values()) > 1.0 + 1e-9:
            out.append(Problem(path, f"{where}: probabilities sum to {sum(row.values()):.3f} > 1"))
    return out


#: The first release's perception: every error drawn afresh per frame (suite ``val_independent``).
INDEPENDENT: dict[str, float] = {"correlation": 0.0, "itm_instance_noise": 0.0, "fp_anchors_per_room": 0.0,
                                 "itm_noise": 0.07, "false_positive_rate": 0.05}


@dataclass(frozen=True)
class NoiseModel:
    """The knobs of the simulated detector (see the module docstring for the formulas).

    Defaults and why. They are *calibrated* (DESIGN.md, "Calibrate the default noise"; the
    record is in docs/results.md): each knob was moved from its first guess towards what real
    open-vocabulary stacks do (YOLO-World / Grounding DINO + BLIP-2 ITM in Habitat, as used
    by VLFM and ApexNav), until the non-executive baseline (trees/ablation/non_executive.yaml)
    on scenes/suites/val.yaml reached SR 0.64 with 92% of its failures stops on a look-alike
    or a false positive (window: SR 0.45-0.75, >= 1/3). No executive param or tree was looked
    at or changed while calibrating. First guesses in brackets.

    - ``miss_rate`` 0.15 [0.10]: even a clear, near object is missed in about one frame in
      seven; at our 320x240 (a quarter of Habitat's pixels) near recall of a zero-shot
      detector at a usable threshold is nearer 0.85 than 0.9.
    - ``near_range`` 1.5 m, ``far_range`` 5.0 m, ``far_miss`` 0.85 [0.6]: recall falls
      steeply with distance; at the depth limit 85% of otherwise clear detections are lost
      (reports on VLFM/ApexNav put most detections of small targets within ~3 m).
    - ``min_area_frac`` 0.003 [0.0015] (about 230 px at 320x240, a ~15x15 px box),
      ``full_area_frac`` 0.04 [0.02]: Grounding DINO / YOLO-World recall of objects below
      ~32x32 px at 640x480 is poor; recall saturates only once 4% of the image is covered.
    - ``occlusion_miss`` 0.7, ``truncation_miss`` 0.4 [0.3]: mostly hidden or border-cut
      objects are often missed (truncated views are a known weak spot of box detectors).
    - ``confusion_rate`` 0.35 [0.15] within a look-alike group, ``confusion_score`` 1.0
      [0.9]: sofa/bed/armchair/bench, tv_monitor/picture, plant/decor_plant are the classic
      open-vocabulary confusions, common per frame and *as confident as* a correct label
      (the detector has no notion that it is guessing).
    - ``false_positive_rate`` 0.05 [0.03] per frame in the independent model (0.01 in the
      view-consistent default), scores 0.25-0.70 [0.25-0.55]: sporadic
      hallucinations of the prompted category, a share of them confident enough to pass a
      0.5 threshold (ApexNav reproducers lose about 30% of episodes to false positives).
    - ``score_max`` 0.9, ``score_decay`` 0.12 per metre, ``score_noise`` 0.10 [0.08]:
      confidence falls with distance and jitters frame to frame.
    - ITM 0.32 / 0.24 [0.20] / 0.06 (target / look-alike / other) with noise 0.07 [0.06]
      (independent model; 0.04 per frame plus the 0.06 per-instance offset by default):
      the true target matches the prompt best, but BLIP-2 ITM separates a look-alike only
      weakly (about one noise standard deviation); anything else scores low.

    ``confusions`` overrides rows of the confusion matrix: ``{true: {label: p, ...}}``; a
    row's probabilities must sum to at most 1 (the rest keeps the true label).

    **The view-consistent model is the default** (calibrated 2026-12-18 with the
    non-executive baseline only, on ``val``, to DESIGN.md's window; the iterations are in
    docs/results.md): ``correlation`` 0.85 (a label is the persistent one of the instance's
    view sector and distance band in 85% of frames), ``itm_instance_noise`` 0.06 (a
    per-instance ITM offset, about the target/look-alike gap), with per-frame ``itm_noise``
    lowered to 0.04 and sporadic ``false_positive_rate`` lowered to 0.01, since most false
    positives are now the persistent anchors (``fp_anchors_per_room`` 0.4). The first
    release's independent model is ``correlation: 0, itm_instance_noise: 0,
    fp_anchors_per_room: 0, itm_noise: 0.07, false_positive_rate: 0.05`` (the suite
    ``val_independent``), draw for draw. The shape knobs have first guesses: 8 view sectors (45 degrees, the side an object is seen
    from) and 1 m distance bands (a detector's view of an object changes with its size in the
    image); anchors fire from a 90-degree cone, up to 3.5 m, in 60% of the frames they are in
    view, as a 0.5 m box (a rug, a poster, a patch of wall).

    ``detector`` picks the detector itself: ``simulated`` (this model, the default) or
    ``learned`` (:class:`~consistnav_bt.stack.perception.learned.detector.LearnedDetector`,
    whose errors come from pixels; the other knobs do not apply to it).
    """

    miss_rate: float = 0.15
    near_range: float = 1.5
    far_range: float = 5.0
    far_miss: float = 0.85
    min_area_frac: float = 0.003
    full_area_frac: float = 0.04
    occlusion_miss: float = 0.7
    truncation_miss: float = 0.4
    confusion_rate: float = 0.35
    confusion_score: float = 1.0
    confusions: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    false_positive_rate: float = 0.01
    fp_score_min: float = 0.25
    fp_score_max: float = 0.70
    score_max: float = 0.9
    score_decay: float = 0.12
    score_noise: float = 0.10
    occlusion_score: float = 0.5
    truncation_score: float = 0.8
    itm_target: float = 0.32
    itm_lookalike: float = 0.24
    itm_other: float = 0.06
    itm_noise: float = 0.04
    frame_itm_background: float = 0.05
    correlation: float = 0.85
    view_sectors: int = 8
    distance_band_m: float = 1.0
    itm_instance_noise: float = 0.06
    fp_anchors_per_room: float = 0.4
    fp_anchor_fov_deg: float = 90.0
    fp_anchor_range: float = 3.5
    fp_anchor_fire: float = 0.6
    fp_anchor_size: float = 0.5
    detector: str = "simulated"

    @classmethod
    def independent(cls, **overrides) -> "NoiseModel":
        """The first release's independent per-frame model (:data:`INDEPENDENT`), with ``overrides``."""
        return cls(**{**INDEPENDENT, **overrides})

    def __post_init__(self):
        problem = self.problem()
        if problem is not None:
            raise NoiseConfigError(problem)

    # -- validation -----------------------------------------------------------------------
    def problem(self) -> str | None:
        """The first thing wrong with these knobs, as one line, or None (see :data:`KNOBS`)."""
        found = _value_problems({f.name: getattr(self, f.name) for f in fields(self)}, written=set())
        return found[0][1] if found else None

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None, file: str | None = None,
                     base: "NoiseModel | None" = None) -> "NoiseModel":
        """The defaults (or ``base``) overridden by a suite's ``perception:`` mapping.

        Raises :class:`NoiseConfigError` with one line naming the knob, e.g.
        ``perception: unknown knob 'mis_rate'; did you mean 'miss_rate'?`` (the first of
        :func:`knob_problems`; a suite reports all of them, each at its place).
        """
        base = base or cls()
        if mapping is None:
            return base
        found = knob_problems(mapping, base)
        if found:
            raise NoiseConfigError(found[0][1], file)
        return replace(base, **dict(mapping))

    def as_dict(self) -> dict[str, Any]:
        """Every knob and its value (for docs, result records and snapshots)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["confusions"] = {k: dict(v) for k, v in self.confusions.items()}
        return out

    # -- the model ------------------------------------------------------------------------
    def confusion_row(self, true: str) -> dict[str, float]:
        """``P(label | true)`` over labels, including the true label itself."""
        if true in self.confusions:
            row = {k: float(v) for k, v in self.confusions[true].items() if k != true}
        else:
            others = sorted(lookalike_group(true) - {true})
            row = {k: self.confusion_rate / len(others) for k in others} if others else {}
        row[true] = max(0.0, 1.0 - sum(row.values()))
        return row

    def distance_factor(self, distance: float):
        """``f_dist``: 1 up to ``near_range``, linear to ``1 - far_miss`` at ``far_range``."""
        t = (distance - self.near_range) / (self.far_range - self.near_range)
        t = min(max(t, 0.0), 1.0) if isinstance(t, float) else t.clip(0.0, 1.0)
        return 1.0 - self.far_miss * t

    def area_factor(self, area_frac):
        """``f_area``: 0 below ``min_area_frac``, linear to 1 at ``full_area_frac``."""
        t = (area_frac - self.min_area_frac) / (self.full_area_frac - self.min_area_frac)
        return min(max(t, 0.0), 1.0) if isinstance(t, float) else t.clip(0.0, 1.0)

    def detect_probability(self, distance: float, area_frac: float, occlusion: float,
                           truncated: bool) -> float:
        """Per-frame probability that a visible object is detected (module docstring)."""
        p = (1.0 - self.miss_rate) * self.distance_factor(float(distance)) \
            * self.area_factor(float(area_frac)) * (1.0 - self.occlusion_miss * float(occlusion))
        if truncated:
            p *= 1.0 - self.truncation_miss
        return min(max(p, 0.0), 1.0)

    def mean_score(self, distance: float, area_frac: float, occlusion: float,
                   truncated: bool) -> float:
        """Noise-free detector confidence of a correctly labelled object."""
        s = self.score_max * math.exp(-self.score_decay * max(0.0, float(distance) - self.near_range))
        s *= math.sqrt(self.area_factor(float(area_frac))) * (1.0 - self.occlusion_score * float(occlusion))
        if truncated:
            s *= self.truncation_score
        return s

    @property
    def view_consistent(self) -> bool:
        """True if any view-consistent effect is on (``correlation``, ``itm_instance_noise``,
        ``fp_anchors_per_room`` above 0): then the whole-frame ITM comes from the frame's
        detections only. All off is today's independent model, draw for draw."""
        return self.correlation > 0 or self.itm_instance_noise > 0 or self.fp_anchors_per_room > 0

    def itm_mean(self, true: str, target: str) -> float:
        """Mean ITM-like score of an object of category ``true`` for the prompt ``target``."""
        if true == target:
            return self.itm_target
        if true in lookalike_group(target):
            return self.itm_lookalike
        return self.itm_other


def _suggest(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


_DEFAULTS: dict[str, Any] = {f.name: f.default if f.default_factory is MISSING else f.default_factory()
                             for f in fields(NoiseModel)}
