"""The planning methods' arrays (``control.planning``) from a learned model or the plant.

- ``plan``: the posture graph of a learned forward model (``learned_graph``): one node per
  classifier whose condition centre lies inside the joint ranges, at that centre (the model's
  ``posture_conditions``, in its own posture frame); the node's Jacobian the match set's
  fitness-weighted mean there (the map the pseudo-inverse controller inverts); edges where two
  conditions overlap (exact ellipsoid or box tests in the model's normalised posture space); the
  hand map integrated from the predicted hand changes alone. No MuJoCo kinematics: the only hand
  position a plan uses is the observed one it starts from.
- ``plan-oracle``: the ceiling (``true_graph``): nodes at seeded uniform postures, the plant's true
  Jacobians and hand positions there (``control.context.Kinematics``), edges to the nearest
  neighbours; the direct movement is simulated on the true Jacobian.

Building a learned graph takes a few seconds (60k-iteration model of the paper's arm: 6029 nodes,
58908 edges); it is built once per model object and kept (``_GRAPHS``).
"""
from __future__ import annotations

import weakref

import numpy as np

from control.context import ArmContext, Kinematics
from control.inverse import OracleInverse, PseudoInverse
from control.planned import PlannedReach
from control.planning import (
    PostureGraph,
    PosturePlanner,
    box_overlap_edges,
    ellipsoid_overlap_edges,
    mean_jacobian,
    nearest_edges,
    neighbour_edges,
)
from tasks.learned.forward import ArmForwardModel

__all__ = ["learned_graph", "condition_axes", "true_graph", "plan_controller", "plan_oracle_controller", "TRUE_NODES",
           "PLANNER_OPTIONS"]

#: Nodes of the true-kinematics graph (about as many as a 60k model of the paper's arm has).
TRUE_NODES = 6000
#: Nearest neighbours each true-graph node is joined to.
TRUE_NEIGHBOURS = 12

#: Overlap is tested with each node's this many nearest centres (the shortest edges are among them).
CANDIDATES_PER_NODE = 48
#: Each node keeps its this many shortest overlap edges (``control.planning.nearest_edges``).
EDGES_PER_NODE = 16

_GRAPHS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_TRUE_GRAPHS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()

#: The options of the planning methods: the planner's (``control.planning.PosturePlanner``; its
#: ``patience`` as ``patience_simulated``), the controller's (``control.planned.PlannedReach``) and
#: the greedy pseudo-inverse's ``damping``.
PLANNER_OPTIONS = ("hand_weight", "goal_tolerance", "link", "max_correction_deg", "patience_simulated")
PLANNED_OPTIONS = ("step_deg", "norm", "approach", "always_plan", "drift_tolerance", "waypoint_tolerance_deg",
                   "patience", "max_plans", "damping")


def learned_graph(model: ArmForwardModel) -> PostureGraph:
    """The posture graph of an ``ArmForwardModel`` (module docstring); cached per model object."""
    graph = _GRAPHS.get(model)
    if graph is None:
        graph = _GRAPHS[model] = _learned_graph(model)
    return graph


def _learned_graph(model: ArmForwardModel) -> PostureGraph:
    c = model.posture_conditions()
    if len(c.unit) < 2:
        raise ValueError(f"the model has {len(c.unit)} classifier(s) inside its joint ranges; a posture graph needs "
                         "at least 2")
    if c.interval:
        edges = box_overlap_edges(c.unit, c.stretch)
    else:
        edges = ellipsoid_overlap_edges(c.unit, condition_axes(c.rotation, c.stretch),
                                        candidates=neighbour_edges(c.unit, CANDIDATES_PER_NODE))
    edges = nearest_edges(c.unit, edges, EDGES_PER_NODE)
    J, num, fit, off = model.jacobians_batch(c.postures_deg)
    means = np.empty((len(c.postures_deg),) + J.shape[1:])
    for r in range(len(means)):
        rows = slice(off[r], off[r + 1])
        means[r] = mean_jacobian(J[rows], num[rows], fit[rows])
    return PostureGraph.build(c.postures_deg, means, edges)


def condition_axes(rotation: np.ndarray, stretch: np.ndarray) -> np.ndarray:
    """The matrices A (M, n, n) of XCSF's ellipsoid conditions as ``ellipsoid_overlap_edges`` takes
    them: x lies inside condition i iff ``|A_i (x - c_i)| <= 1``, A = diag(1/s) R^T (R's columns
    are the condition's axes, ``XCSF.classifiers``; an axis ellipsoid's R is the identity)."""
    return np.swapaxes(rotation, 1, 2) / stretch[:, :, None]


def true_graph(kinematics: Kinematics, ranges_deg, n_nodes: int = TRUE_NODES, seed: int = 0) -> PostureGraph:
    """A posture graph on the plant's true kinematics (module docstring) within ``ranges_deg``."""
    ranges = np.asarray(ranges_deg, dtype=float)
    q = np.random.default_rng(seed).uniform(ranges[:, 0], ranges[:, 1], size=(n_nodes, len(ranges)))
    J = np.stack([kinematics.jacobian(p) for p in q])
    edges = neighbour_edges((q - ranges[:, 0]) / (ranges[:, 1] - ranges[:, 0]), TRUE_NEIGHBOURS)
    return PostureGraph.build(q, J, edges, hands=kinematics.hands(q))


def _split_options(options: dict) -> tuple[dict, dict]:
    """(the planner's options, the controller's) of a planning method's options."""
    planner = {k: options.pop(k) for k in PLANNER_OPTIONS if k in options}
    if "patience_simulated" in planner:
        planner["patience"] = planner.pop("patience_simulated")
    return planner, options


def plan_controller(context: ArmContext, model: ArmForwardModel, *, damping: float | None = None,
                    **options) -> PlannedReach:
    """The ``plan`` method's controller over a learned forward model: the graph of ``learned_graph``,
    the learned pseudo-inverse (``pinv``'s defaults, the arm's damping) as the greedy controller, the
    arm's success radius. Planner and controller options (``PLANNER_OPTIONS``, ``PLANNED_OPTIONS``)."""
    if not isinstance(model, ArmForwardModel):
        raise TypeError(f"method 'plan' plans over a learned forward model (an ArmForwardModel), got "
                        f"{type(model).__name__}")
    planner_options, options = _split_options(options)
    greedy = PseudoInverse(damping=context.damping_or(0.05) if damping is None else damping,
                           joint_ranges_deg=context.ranges_deg)
    planner = PosturePlanner(learned_graph(model), model.jacobians, greedy, context.ranges_deg, context.success_radius,
                             **planner_options)
    return PlannedReach(planner, locked_joints=context.locked_joints, **options)


def plan_oracle_controller(context: ArmContext, *, damping: float | None = None, **options) -> PlannedReach:
    """The ``plan-oracle`` method's controller: ``true_graph`` of the arm's kinematics, the oracle as
    the greedy controller, direct movements simulated on the true Jacobian."""
    kinematics = context.kinematics
    if kinematics is None:
        raise ValueError("method 'plan-oracle' plans on the plant's true kinematics: the arm context has none")
    planner_options, options = _split_options(options)
    graph = _TRUE_GRAPHS.get(kinematics)
    if graph is None:
        graph = _TRUE_GRAPHS[kinematics] = true_graph(kinematics, context.ranges_deg)
    one = np.ones(1)

    def true_jacobian(posture_deg):
        return kinematics.jacobian(posture_deg)[None], one, one

    greedy = OracleInverse(damping=context.damping_or(0.01) if damping is None else damping,
                           joint_ranges_deg=context.ranges_deg)
    planner = PosturePlanner(graph, true_jacobian, greedy, context.ranges_deg, context.success_radius,
                             **planner_options)
    return PlannedReach(planner, locked_joints=context.locked_joints, **options)
