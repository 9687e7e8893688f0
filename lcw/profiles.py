"""Named RHC profiles: the option sets of lcw.rhc measured against disturbances, by name.

Each profile is one of the two base controllers with some :class:`lcw.rhc.RHCSettings` fields replaced:

- ``rhc``: the paper's RHC, 1-step horizon (the defaults); ``rhc2``: a 2-step horizon with the step end
  (step angle, final leg rates) free, ``horizon=2, family=ReferenceFamily(end_parameters=True)``.
- ``rhc-r``, ``rhc2-r``: robustness settings (notes/robustness.md), :func:`robust`.
- ``rhc-o``, ``rhc2-o``: the disturbance observer (notes/observer.md), :func:`observer`.
- ``rhc-s``, ``rhc2-s``: the slope profile (notes/slope.md), :func:`slope`.
- ``rhc-a``, ``rhc2-a``, ``rhc-at``, ``rhc2-at``: the adaptive torso mass (notes/adaptive.md), :func:`adaptive`.
- ``rhc-n``: the noise profile (notes/noise.md), :func:`noise`.
- ``rhc-p``, ``rhc-pl``: the push profile, free step end with a look-ahead (notes/push.md), :func:`push`.

Every option is off in the defaults; what each profile gains and costs is measured in the notes named above.
``profile(name, decisions, **options)`` gives the settings and a label for tables; the options are the
keyword arguments of the profile's function.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from lcw.errors import ControllerError
from lcw.reference import ReferenceFamily
from lcw.rhc import RHCSettings
from lcw.tracking import TrackingGains, TrackingLimits

BASES: dict[str, str] = {"rhc": "RHC (N_c = {decisions})", "rhc2": "RHC, 2-step horizon with free step end"}
"""The base controllers and their labels (``{decisions}``: N_c)."""

ROBUST_PARTS = ("limits", "hold", "checks", "reference")
"""Parts of :func:`robust`. limits: contact- and torque-aware tracking (TrackingLimits at the RHC's u_max and
mu); hold: the end velocity held past the planned impact; checks: event-triggered re-planning on the
tracking error every ``check_interval`` s; reference: mid-step decisions plan from the reference's leg state
when the legs are within the threshold (against sensor noise)."""


def base_settings(base: str, decisions: int | None = None) -> RHCSettings:
    """The settings of a base controller (``rhc`` or ``rhc2``, see :data:`BASES`) with N_c = ``decisions``
    (None: the default 10)."""
    if base not in BASES:
        raise ControllerError(f"unknown base controller {base!r}; choose one of {tuple(BASES)}")
    kwargs: dict[str, Any] = {} if decisions is None else {"decisions": decisions}
    if base == "rhc2":
        kwargs.update(horizon=2, family=ReferenceFamily(end_parameters=True))
    return RHCSettings(**kwargs)


def robust(
    base: RHCSettings,
    check_interval: float = 0.01,
    parts: tuple[str, ...] = ROBUST_PARTS,
    frequency: float | None = None,
) -> tuple[dict, str]:
    """Robustness settings (notes/robustness.md): the :data:`ROBUST_PARTS` in ``parts``, re-planning checks
    every ``check_interval`` s, leg tracking at ``frequency`` rad/s (None: the base's)."""
    unknown = set(parts) - set(ROBUST_PARTS)
    if unknown:
        raise ControllerError(f"unknown robust parts {sorted(unknown)}; choose from {ROBUST_PARTS}")
    limits = TrackingLimits(u_max=base.u_max, mu=base.mu) if "limits" in parts else None
    what = "+".join(p if p != "checks" else f"checks {check_interval * 1e3:g} ms" for p in parts)
    if frequency:
        what += f", tracking {frequency:g} rad/s"
    return {
        "tracking": TrackingGains(frequency or base.tracking.frequency, base.tracking.damping, limits),
        "check_interval": check_interval if "checks" in parts else 0.0,
        "hold_end_velocity": "hold" in parts,
        "plan_from_reference": "reference" in parts,
    }, f"robust ({what or 'none'})"


def observer(
    base: RHCSettings, gain: float = 1.0, bound: float = 15.0, rate: float = 0.5
) -> tuple[dict, str]:
    """The disturbance observer (notes/observer.md): gain (in (0, 1]), bound |delta| <= ``bound`` N m, at
    most ``rate`` N m of change per decision."""
    label = f"disturbance observer (gain {gain:g}, |delta| <= {bound:g} N m, <= {rate:g} N m per decision)"
    return {
        "disturbance_observer": True,
        "observer_gain": gain,
        "disturbance_bound": bound,
        "disturbance_rate": rate,
    }, label


def slope(
    base: RHCSettings, rate: float = 0.5, bound: float = 15.0, median: bool = False, forces: bool = False
) -> tuple[dict, str]:
    """The slope profile (notes/slope.md): the observer (``rate`` N m per decision, ``bound`` N m) whose first
    decision of each step starts from the better of the warm start and the warm start shifted by the linear
    guess for delta (``best_first_start``); ``median``: the median filter on the estimate
    (``disturbance_median``); ``forces``: the slope's tangential gravity in the predicted stance force
    (``slope_forces``)."""
    label = (
        f"slope profile (observer{' with median filter' if median else ''}, |delta| <= {bound:g} N m, "
        f"<= {rate:g} N m per decision; best first start{'; slope forces' if forces else ''})"
    )
    return {
        "disturbance_observer": True,
        "disturbance_bound": bound,
        "disturbance_rate": rate,
        "disturbance_median": median,
        "best_first_start": True,
        "slope_forces": forces,
    }, label


def adaptive(
    base: RHCSettings, rate: float = 0.5, memory: float = 0.9, tracking: bool = False
) -> tuple[dict, str]:
    """The adaptive torso mass (notes/adaptive.md): at most ``rate`` kg of change per decision, forgetting
    factor ``memory`` in [0, 1); ``tracking``: the legs tracked on the estimated model too."""
    label = f"adaptive torso mass (<= {rate:g} kg per decision, memory {memory:g}{', adapted tracking' if tracking else ''})"
    return {
        "estimate_torso_mass": True,
        "torso_mass_rate": rate,
        "torso_mass_memory": memory,
        "adapt_tracking": tracking,
    }, label


def noise(
    base: RHCSettings,
    gain: float = 0.3,
    midstep_weight: float = 1.0,
    first_weight: float = 0.1,
    frequency: float = 15.0,
) -> tuple[dict, str]:
    """The noise profile (notes/noise.md): decisions plan from the state estimate (torso gain ``gain``, legs
    on their reference), torque-change weight ``first_weight`` at a step's first decision and
    ``midstep_weight`` at the later ones, leg tracking at ``frequency`` rad/s. 1-step RHC only: on rhc2 these
    weights make the orbit unstable (dominant multiplier 1.9)."""
    label = (
        f"noise profile (state estimate, torso gain {gain:g}; rho {first_weight:g} / {midstep_weight:g} "
        f"first / later decisions; tracking {frequency:g} rad/s)"
    )
    return {
        "state_estimate": True,
        "estimate_gain": (0.0, gain),
        "midstep_torque_weight": midstep_weight,
        "torque_weight": first_weight,
        "tracking": TrackingGains(frequency, base.tracking.damping, None),
    }, label


def push(
    base: RHCSettings, end_weight: float = 0.3, next_step_weight: float = 1.0, limits: bool = False
) -> tuple[dict, str]:
    """The push profile (notes/push.md): the 1-step RHC with the step end S2^f free (eq. 12's design
    parameter: step angle and final leg rates), weighted ``end_weight`` per rad^2 and (rad/s)^2, the
    look-ahead on the post-impact state (``next_step_weight``) and ``full_state_first_guess``; ``limits``:
    the contact- and torque-aware leg tracking (TrackingLimits at the RHC's u_max, mu) too."""
    extra: dict[str, Any] = {}
    label = f"free step end (end weight {end_weight:g}, next-step weight {next_step_weight:g})"
    if limits:
        lim = TrackingLimits(u_max=base.u_max, mu=base.mu)
        extra["tracking"] = TrackingGains(base.tracking.frequency, base.tracking.damping, lim)
        label += ", tracking limits"
    return {
        "family": ReferenceFamily(end_parameters=True),
        "end_weight": end_weight,
        "next_step_weight": next_step_weight,
        "full_state_first_guess": True,
        **extra,
    }, label


@dataclass(frozen=True)
class ProfileKind:
    """A profile by name: its base controller, the function of its options, and fixed options."""

    base: str
    options: Callable[..., tuple[dict, str]]
    fixed: tuple[tuple[str, Any], ...] = ()


PROFILES: dict[str, ProfileKind] = {
    "rhc-r": ProfileKind("rhc", robust),
    "rhc2-r": ProfileKind("rhc2", robust),
    "rhc-o": ProfileKind("rhc", observer),
    "rhc2-o": ProfileKind("rhc2", observer),
    "rhc-s": ProfileKind("rhc", slope),
    "rhc2-s": ProfileKind("rhc2", slope),
    "rhc-a": ProfileKind("rhc", adaptive),
    "rhc2-a": ProfileKind("rhc2", adaptive),
    "rhc-at": ProfileKind("rhc", adaptive, (("tracking", True),)),
    "rhc2-at": ProfileKind("rhc2", adaptive, (("tracking", True),)),
    "rhc-n": ProfileKind("rhc", noise),
    "rhc-p": ProfileKind("rhc", push),
    "rhc-pl": ProfileKind("rhc", push, (("limits", True),)),
}
"""The named profiles (module doc)."""


def profile(name: str, decisions: int | None = None, **options: Any) -> tuple[RHCSettings, str]:
    """(settings, label) of the profile ``name`` (:data:`PROFILES`, or a base of :data:`BASES`) with N_c =
    ``decisions`` (None: 10) and the ``options`` of its function (e.g. ``profile("rhc-p", end_weight=0.5)``).
    The label is the base's followed by the profile's. Raises ControllerError on an unknown name or option,
    or settings out of their ranges."""
    if name in BASES:
        if options:
            raise ControllerError(f"the base controller {name!r} takes no options, got {sorted(options)}")
        settings = base_settings(name, decisions)
        return settings, BASES[name].format(decisions=settings.decisions)
    kind = PROFILES.get(name)
    if kind is None:
        raise ControllerError(f"unknown RHC profile {name!r}; choose one of {(*BASES, *PROFILES)}")
    base = base_settings(kind.base, decisions)
    try:
        overrides, label = kind.options(base, **dict(kind.fixed), **options)
    except TypeError as e:  # an option the profile does not have
        raise ControllerError(f"profile {name!r}: {e}") from None
    return replace(base, **overrides), f"{BASES[kind.base].format(decisions=base.decisions)}, {label}"
