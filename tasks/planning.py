"""The planning methods' arrays (``control.planning``) from a learned model or the plant.

- ``plan``: the posture graph of a learned forward model (``learned_graph``): one node per
  classifier whose condition centre lies inside the joint ranges, at that centre; the node's
  Jacobian the match set's fitness-weighted mean there (the map the pseudo-inverse controller
  inverts); edges where two conditions overlap (exact ellipsoid or box tests in the model's
  normalised posture space); the hand map integrated from the predicted hand changes alone. No
  MuJoCo kinematics: the only hand position a plan uses is the observed one it starts from.
- ``plan-oracle``: the ceiling (``true_graph``): nodes at seeded uniform postures, MuJoCo's true
  Jacobians and hand positions there, edges to the nearest neighbours; the direct movement is
  simulated on the true Jacobian.

Building a learned graph takes a few seconds (60k-iteration model of the paper's arm: 6029 nodes,
58908 edges); it is built once per model object and kept (``_GRAPHS``).
"""
from __future__ import annotations

import os
import weakref

import numpy as np

from control.inverse import OracleInverse, PseudoInverse
from control.planned import PlannedReach
from control.planning import PostureGraph, PosturePlanner, box_overlap_edges, ellipsoid_overlap_edges, nearest_edges, neighbour_edges
from tasks import arm
from tasks.forward_model import ArmForwardModel
from tasks.reach_tests import success_radius

__all__ = ["learned_graph", "true_graph", "plan_controller", "plan_oracle_controller", "TRUE_NODES"]

#: Nodes of the true-kinematics graph (about as many as a 60k model of the paper's arm has).
TRUE_NODES = 6000
#: Nearest neighbours each true-graph node is joined to.
TRUE_NEIGHBOURS = 12

#: Overlap is tested with each node's this many nearest centres (the shortest edges are among them).
CANDIDATES_PER_NODE = 48
#: Each node keeps its this many shortest overlap edges (``control.planning.nearest_edges``).
EDGES_PER_NODE = 16

_GRAPHS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def learned_graph(model: ArmForwardModel) -> PostureGraph:
    """The posture graph of an ``ArmForwardModel`` (module docstring); cached per model object."""
    graph = _GRAPHS.get(model)
    if graph is None:
        graph = _GRAPHS[model] = _learned_graph(model)
    return graph


def _learned_graph(model: ArmForwardModel) -> PostureGraph:
    xcsf = model.xcsf
    c = xcsf.classifiers()
    if len(c["center"]) < 2:
        raise ValueError(f"the model has {len(c['center'])} classifier(s); a posture graph needs at least 2")
    ranges = np.asarray(model.arm_record["ranges_deg"], dtype=float)
    span = ranges[:, 1] - ranges[:, 0]
    scale = np.asarray(xcsf.condition_scale_, dtype=float)
    unit = np.asarray(xcsf.condition_low_, dtype=float) + c["center"] * scale  # the normalised posture
    inside = np.all((unit >= 0) & (unit <= 1), axis=1)
    unit, stretch, rotation = unit[inside], c["stretch"][inside] * scale, c["rotation"][inside]
    if xcsf.condition == "interval":
        edges = box_overlap_edges(unit, stretch)
    else:  # x inside iff |diag(1/s) R^T (x - c)| < 1 (an axis ellipsoid's R is the identity)
        edges = ellipsoid_overlap_edges(unit, np.swapaxes(rotation, 1, 2) / stretch[:, :, None],
                                        candidates=neighbour_edges(unit, CANDIDATES_PER_NODE))
    edges = nearest_edges(unit, edges, EDGES_PER_NODE)
    postures = ranges[:, 0] + unit * span
    J, num, fit, off = model.jacobians_batch(postures)
    means = np.empty((len(postures),) + J.shape[1:])
    for r in range(len(postures)):
        rows = slice(off[r], off[r + 1])
        w = fit[rows] if fit[rows].sum() > 0 else num[rows]
        means[r] = np.einsum("m,mdn->dn", w / w.sum(), J[rows])
    return PostureGraph.build(postures, means, edges)


def true_graph(physics: arm.ArmPhysics, n_nodes: int = TRUE_NODES, seed: int = 0) -> PostureGraph:
    """A posture graph on the plant's true kinematics (module docstring)."""
    ranges = arm.control_ranges(physics)
    q = np.random.default_rng(seed).uniform(ranges[:, 0], ranges[:, 1], size=(n_nodes, len(ranges)))
    J = np.empty((n_nodes, physics.spec.hand_dims, len(ranges)))
    for i, p in enumerate(q):
        physics.set_posture(p)
        J[i] = physics.hand_jacobian()
    edges = neighbour_edges((q - ranges[:, 0]) / (ranges[:, 1] - ranges[:, 0]), TRUE_NEIGHBOURS)
    return PostureGraph.build(q, J, edges, hands=arm.hand_positions(q, physics))


def _planner_options(kwargs):
    keys = ("hand_weight", "goal_tolerance", "link", "max_correction_deg", "patience_simulated")
    opts = {k: kwargs.pop(k) for k in keys if k in kwargs}
    if "patience_simulated" in opts:
        opts["patience"] = opts.pop("patience_simulated")
    return opts


def plan_controller(model: ArmForwardModel | None = None, arm_path: str | os.PathLike | None = None, joint_ranges_deg=None,
                    damping: float = 0.05, **kwargs) -> PlannedReach:
    """The ``plan`` method's controller over a learned model (``ArmForwardModel``): the graph of
    ``learned_graph``, the learned pseudo-inverse (``pinv``'s defaults) as the greedy controller, the
    arm's success radius. Planner keywords (``PosturePlanner``) and the controller's
    (``PlannedReach``) may be given."""
    if model is None or not callable(getattr(model, "jacobians_batch", None)):
        raise ValueError("method 'plan' needs a learned model (an ArmForwardModel): give --model MODEL")
    path = arm_path if arm_path is not None else model.arm_path()
    ranges = np.asarray(model.arm_record["ranges_deg"] if joint_ranges_deg is None else joint_ranges_deg, float)
    greedy = PseudoInverse(damping=damping, joint_ranges_deg=ranges)
    planner = PosturePlanner(learned_graph(model), model.jacobians, greedy, ranges, success_radius(path),
                             **_planner_options(kwargs))
    return PlannedReach(planner, **kwargs)


_TRUE_GRAPHS: dict = {}


def plan_oracle_controller(arm_path: str | os.PathLike | None = None, joint_ranges_deg=None,
                           damping: float = 0.01, **kwargs) -> PlannedReach:
    """The ``plan-oracle`` method's controller: ``true_graph`` of the arm, the oracle as the greedy
    controller, direct movements simulated on MuJoCo's true Jacobian (its own physics)."""
    path = str(arm.MODEL_PATH if arm_path is None else arm_path)
    physics = arm.load_physics(path)
    ranges = arm.control_ranges(physics) if joint_ranges_deg is None else np.asarray(joint_ranges_deg, float)
    key = os.path.realpath(path)
    if key not in _TRUE_GRAPHS:
        _TRUE_GRAPHS[key] = true_graph(physics)
    one = np.ones(1)

    def true_jacobian(posture_deg):
        physics.set_posture(np.clip(posture_deg, ranges[:, 0], ranges[:, 1]))
        return physics.hand_jacobian()[None], one, one

    greedy = OracleInverse(damping=damping, joint_ranges_deg=ranges)
    planner = PosturePlanner(_TRUE_GRAPHS[key], true_jacobian, greedy, ranges, success_radius(path),
                             **_planner_options(kwargs))
    return PlannedReach(planner, **kwargs)
