"""What the controller keeps: its belief about the model, the plan in force, and a record of each decision."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.planning.horizon import HorizonPrediction
from lcw.planning.prediction import TorsoPredictor
from lcw.planning.reference import Reference


@dataclass(frozen=True)
class Belief:
    """What the controller believes of the model when it plans (updated by the estimators).

    Attributes:
        disturbance: the disturbance torque delta on the unactuated row the predictions use (N m),
            ``a^T (M ddq + N + G) = delta``; 0 without a disturbance observer.
        torso_mass: the torso mass MT the predictions use (kg): the model's, or the estimate.
        predictor: the one-step prediction on that model (the model's, or one with the estimated torso mass).
        raw_disturbance: the disturbance observer's own estimate of the last interval (its median filter
            remembers it; None before there is one).
        mass_information: the torso-mass estimate's accumulated information ``J^T W J`` (weighted
            rad^2/kg^2).
        slope: the ground slope the predictions use (rad, + downhill): 0, or the model estimate's.
        information: the model estimate's accumulated information on (slope, torso mass), 2x2 (None before
            there is one; :class:`lcw.rhc.ModelEstimator`).
        pending: the model estimate's last interval, waiting for the next one to confirm it
            (``ModelEstimator.confirm``): (J^T W J, J^T W r, weighted |r|, the belief it was predicted on), or
            None.
        prediction_bias: the state estimate's learned bias of its torso prediction
            (:attr:`lcw.rhc.PredictedState.bias_rate`), rows (mid-step decisions, step starts), columns
            (q3 in rad, dq3 in rad/s); None before there is one.
        impact_offset: the impact estimate's learned offset of the torso state at the end of an impact that
            lasts from the plan's post-impact prediction (q3 rad, dq3 rad/s;
            :class:`lcw.rhc.ImpactEstimator`); None before there is one (the decisions then aim at S1^f).
    """

    disturbance: float
    torso_mass: float
    predictor: TorsoPredictor
    raw_disturbance: float | None = None
    mass_information: float = 0.0
    slope: float = 0.0
    information: np.ndarray | None = None
    pending: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None
    prediction_bias: np.ndarray | None = None
    impact_offset: np.ndarray | None = None


@dataclass(frozen=True)
class Touchdown:
    """An impact that lasted, as the step it starts sees it (reported by an engine whose impacts are not
    instantaneous, :meth:`lcw.rhc.RHCController.touchdown`).

    Attributes:
        duration: from the touchdown to the start of the step (s), > 0.
        rotation: how far the landing leg turned meanwhile (rad): the step's start stance angle less the swing
            angle at the touchdown.
        advance: how far the torso state (q3, dq3) moves on the orbit aimed at while its stance leg turns by
            ``rotation`` (rad, rad/s; :meth:`lcw.sim.Trajectory.torso_advance`).
        torso: the torso state (q3, dq3) measured at the step's start (rad, rad/s).
    """

    duration: float
    rotation: float
    advance: np.ndarray
    torso: np.ndarray


@dataclass(frozen=True)
class Plan:
    """The plan in force: decided at time ``t`` of step ``step`` from the torso state ``torso`` = S1(t) with
    ``belief``.

    Attributes:
        P: the decision vector (p of the present step, and of the next one with a 2-step horizon).
        prediction: its prediction over the horizon; ``prediction.references[0]`` is the leg reference the
            legs track (:attr:`reference`).
        legs_offset: how far the measured legs were from the reference's start (largest |z2 - z2_ref| in rad,
            |dz2 - dz2_ref| in rad/s): zero when the plan starts from the measured legs, the measurement's
            deviation when it starts from the reference's legs (:class:`lcw.rhc.ReferenceLegs`).
    """

    step: int
    t: float
    torso: np.ndarray
    P: np.ndarray
    prediction: HorizonPrediction
    belief: Belief
    legs_offset: tuple[float, float] = (0.0, 0.0)

    @property
    def reference(self) -> Reference:
        """The leg reference of the present step."""
        return self.prediction.references[0]


@dataclass
class DecisionRecord:
    """One decision of the controller.

    Attributes:
        step: step index; index: i of tau_k^i; t: time (s); eta: remaining time (s).
        iterations: QPs solved.
        failed: a QP failed or no iterate was physical (the best physical plan, or the previous one, was
            kept).
        status: last QP status, "converged" (nothing to do) or what was kept.
        predicted_error: torso error (RMS over q3, dq3 of the weighted errors) of the plan in force after the
            last impact of the horizon; initial_error: the same for the starting plan.
        next_impact_error: the same after the next impact.
        p: the decision vector P of the plan in force.
        peak_torque: largest |u| on the plan's samples (N m).
        wall_time: time spent in the decision (s).
        disturbance: the disturbance torque delta on the unactuated row the decision planned with (N m;
            0 without a disturbance observer).
        torso_mass: the torso mass MT the decision's predictions used (kg): the model's, or the estimate.
        slope: the ground slope the decision's predictions used (rad): 0, or the estimate.
        target: the target S1^f the decision aimed at (rad, rad/s).
    """

    step: int
    index: int
    t: float
    eta: float
    iterations: int
    failed: bool
    status: str
    predicted_error: float
    initial_error: float
    next_impact_error: float
    p: np.ndarray
    peak_torque: float
    wall_time: float
    disturbance: float = 0.0
    torso_mass: float = math.nan
    slope: float = 0.0
    target: np.ndarray | None = None
