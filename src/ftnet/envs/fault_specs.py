"""What a scripted fault is and how the commands spell it (``--fault TARGET[:enc]=VALUE[@SECONDS]``): the kinds of
:mod:`ftnet.envs.faults` (the paper's weak motor of Eq. 7 and, beyond the paper, locks, intermittent motors and
encoder faults), one :class:`FaultSpec` per joint, and the parser. Needs neither torch nor the configs, so that a
deployment on the robot's own computer (Python 3.8, numpy alone) reads the same ``--fault`` as play.py and the
evaluation."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ftnet import go1

MOTOR_KINDS = ("weak", "lock", "intermittent", "intermittent_random")
"""What happens to a joint's drive (``FaultState.kind`` holds the index)."""
ENCODER_KINDS = ("enc_stuck", "enc_bias", "enc_noise")
"""What happens to a joint's encoder reading (``FaultState.enc_kind`` holds the index + 1; 0: none)."""
KINDS = MOTOR_KINDS + ENCODER_KINDS


@dataclass(frozen=True)
class FaultSpec:
    """One scripted fault of one joint from ``onset_s`` seconds on: ``kind`` (:data:`KINDS`) with strength
    ``alpha`` (weak; intermittent: while cut out) and ``value`` (intermittent: period or mean dwell, s; enc_bias:
    rad; enc_noise: standard deviation, rad)."""

    joint: int
    alpha: float = 0.0
    onset_s: float = 0.0
    kind: str = "weak"
    value: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown fault kind {self.kind!r}; kinds: {', '.join(KINDS)}")


LEG_JOINTS = {leg: tuple(range(3 * i, 3 * i + 3)) for i, leg in enumerate(go1.LEGS)}
"""A leg's hip, thigh and calf (``FR_leg`` in a fault spec)."""

FAULT_SYNTAX = (
    "TARGET[:enc]=VALUE[@SECONDS], TARGET a joint (" + ", ".join(go1.JOINT_NAMES) + ") or a leg ("
    + ", ".join(f"{leg}_leg" for leg in go1.LEGS) + "); motor VALUE: ALPHA in [0, 1] (weak motor, Eq. 7), lock, "
    "intermittentP (off and on every P s), intermittent-randomP (at random, mean P s); encoder VALUE (with :enc): "
    "stuck, biasB (B rad), noiseS (S rad standard deviation); e.g. FR_calf=0.0@4, FR_leg=lock@4, "
    "FR_calf:enc=bias0.3@4, FR_calf=intermittent0.5@4"
)
"""What ``--fault`` accepts."""

_SPEC = re.compile(r"^(?P<target>[A-Za-z]{2}_[a-z]+)(?P<enc>:enc)?=(?P<value>[^@]+)(@(?P<t>.*))?$")
_NUMBER = r"([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)"
_MOTOR_VALUES = {"intermittent": re.compile(rf"^intermittent{_NUMBER}$"),
                 "intermittent_random": re.compile(rf"^intermittent-random{_NUMBER}$")}
_ENCODER_VALUES = {"enc_bias": re.compile(r"^bias([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)$"),
                   "enc_noise": re.compile(rf"^noise{_NUMBER}$")}


def parse_fault(text: str) -> tuple[FaultSpec, ...]:
    """Parse one ``--fault`` (:data:`FAULT_SYNTAX`) into one FaultSpec per joint it names (a leg: three); raises
    ValueError with one line naming the problem (the grammar is in the commands' ``--help``)."""
    m = _SPEC.match(text.strip())
    bad = lambda why: ValueError(f"{why} in fault {text!r} (the grammar: --help)")  # noqa: E731
    if not m:
        raise bad("malformed spec")
    target, value = m.group("target"), m.group("value").strip()
    if target in go1.JOINT_NAMES:
        joints = (go1.JOINT_NAMES.index(target),)
    elif target.endswith("_leg") and target[:-4] in LEG_JOINTS:
        joints = LEG_JOINTS[target[:-4]]
    else:
        raise bad(f"unknown joint or leg {target!r} (joints {', '.join(go1.JOINT_NAMES)}; legs "
                  f"{', '.join(f'{leg}_leg' for leg in go1.LEGS)})")
    try:
        onset = float(m.group("t")) if m.group("t") is not None else 0.0
    except ValueError:
        raise bad(f"malformed onset time {m.group('t')!r}") from None
    if not math.isfinite(onset) or onset < 0.0:
        raise bad(f"onset time must not be negative, got {onset}")
    alpha, number = 0.0, 0.0
    if m.group("enc"):
        kind = "enc_stuck" if value == "stuck" else next(
            (k for k, pat in _ENCODER_VALUES.items() if pat.match(value)), None)
        if kind is None:
            raise bad(f"unknown encoder fault {value!r}")
        if kind != "enc_stuck":
            number = float(_ENCODER_VALUES[kind].match(value).group(1))
    elif value == "lock":
        kind = "lock"
    elif any(pat.match(value) for pat in _MOTOR_VALUES.values()):
        kind = next(k for k, pat in _MOTOR_VALUES.items() if pat.match(value))
        number = float(_MOTOR_VALUES[kind].match(value).group(1))
        if number <= 0.0:
            raise bad(f"the intermittent period must be positive, got {number}")
    else:
        kind = "weak"
        try:
            alpha = float(value)
        except ValueError:
            raise bad(f"unknown motor fault {value!r}") from None
        if not 0.0 <= alpha <= 1.0:
            raise bad(f"alpha must be in [0, 1], got {alpha}")
    return tuple(FaultSpec(j, alpha, onset, kind, number) for j in joints)


def parse_faults(texts: list[str]) -> list[FaultSpec]:
    """Every ``--fault`` of a command line, in order; a joint named twice keeps the later motor (or encoder) fault."""
    return [s for text in texts for s in parse_fault(text)]


def fault_label(spec: FaultSpec) -> str:
    """The ``--fault`` text of one joint's fault, without its onset (e.g. ``FR_calf=lock``)."""
    name = go1.JOINT_NAMES[spec.joint]
    return name + {"weak": f"={spec.alpha:g}", "lock": "=lock", "intermittent": f"=intermittent{spec.value:g}",
                   "intermittent_random": f"=intermittent-random{spec.value:g}", "enc_stuck": ":enc=stuck",
                   "enc_bias": f":enc=bias{spec.value:g}", "enc_noise": f":enc=noise{spec.value:g}"}[spec.kind]
