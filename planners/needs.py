"""What a planner needs besides the prior map: declared on its class, met by whoever runs it.

Every planner class lists its :class:`Need` s in ``needs``. The runner of an episode (the
benchmark, the RL evaluation, :func:`vsg_sim.planners.episode.simulate_on_matrix`) meets them
through one function, :func:`vsg_sim.planners.registry.prepare_planner`, so no caller keeps a
list of which planner reads what:

=======================  ====================================================================
need                      how it reaches the planner
=======================  ====================================================================
``MODEL_PROBABILITIES``   ``problem.change_probs``: a model's (N, 3) predictions (DeltaVSG)
``TRUE_PROBABILITIES``    ``problem.change_probs``: the generator's true (N, 3) probabilities
``CLASS_RATES``           constructor ``class_rates``: (C, 3) per-class rates of training data
``ACTIVITY_PRIOR``        constructor ``activity_weights``: (K,) scene-activity prior weights
``SIGHT_DETECTION``       constructor ``detection_by_sight``: the share of changes the sensor
                          reported per line-of-sight bin, on the training split
``POLICY``                constructor ``policy``: a learned policy file (``None``: shipped)
``REALISED_CHANGES``      ``reset(problem, realised)``: the changes of this episode
``TRUE_FUTURES``          constructor ``futures``: (K, N) bool, K outcomes of the pair drawn
                          from the generator's change process (which objects changed, in a
                          way that counts), cascades included
=======================  ====================================================================

True probabilities, true futures and realised changes are ground truth: a planner that needs either is
marked ``*`` in every table and figure (:attr:`Planner.reads_ground_truth
<vsg_sim.planners.base.Planner.reads_ground_truth>`).
"""

from __future__ import annotations

import enum

__all__ = [
    "CONSTRUCTOR_ARGUMENTS",
    "GROUND_TRUTH_NEEDS",
    "PROBABILITY_NEEDS",
    "Need",
]


class Need(enum.StrEnum):
    """An input of a planner beyond the prior map, the robot's pose and what it sensed."""

    MODEL_PROBABILITIES = "model_probabilities"
    TRUE_PROBABILITIES = "true_probabilities"
    CLASS_RATES = "class_rates"
    ACTIVITY_PRIOR = "activity_prior"
    SIGHT_DETECTION = "sight_detection"
    POLICY = "policy"
    REALISED_CHANGES = "realised_changes"
    TRUE_FUTURES = "true_futures"


#: Needs met through ``problem.change_probs`` (a planner declares at most one of them).
PROBABILITY_NEEDS = frozenset({Need.MODEL_PROBABILITIES, Need.TRUE_PROBABILITIES})
#: Needs met through a constructor keyword: need -> keyword.
CONSTRUCTOR_ARGUMENTS = {
    Need.CLASS_RATES: "class_rates",
    Need.ACTIVITY_PRIOR: "activity_weights",
    Need.SIGHT_DETECTION: "detection_by_sight",
    Need.POLICY: "policy",
    Need.TRUE_FUTURES: "futures",
}
#: Needs that read the world's truth (tables mark such planners with ``*``).
GROUND_TRUTH_NEEDS = frozenset({Need.TRUE_PROBABILITIES, Need.TRUE_FUTURES, Need.REALISED_CHANGES})
