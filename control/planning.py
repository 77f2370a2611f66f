"""Planning reaches in posture space over a local linear forward model (beyond the paper; in the
spirit of SURE_REACH, Butz, Herbort & Hoffmann 2007: plan over a posture memory, then move).

The paper's controllers are greedy: each step moves the hand straight toward the goal, which stalls
where that straight path crosses hand positions the arm cannot take (a local minimum of the hand
distance against the joint limits). A planner looks ahead instead, on plain arrays (nothing here
knows XCSF or MuJoCo; ``tasks.planning`` extracts the arrays from a learned model or the plant):

- the posture graph (``PostureGraph``): nodes are postures (a learned model's condition centres),
  each with the local Jacobian there; edges join nodes whose regions overlap
  (``ellipsoid_overlap_edges``, ``box_overlap_edges``) or that are near neighbours
  (``neighbour_edges``);
- the hand map (``integrate_hands``): a forward model of hand *changes* says nothing of where the
  hand is, so the hand at every node is integrated from the predicted displacements along the edges
  (trapezoidal: the mean of both ends' Jacobians times the joint change), by least squares over all
  edges at once (every path between two nodes is averaged, instead of one spanning tree's path
  carrying all its errors), up to a constant that the observed hand fixes when a plan starts;
- the plan (``PosturePlanner.plan``): Dijkstra's shortest path (``shortest_paths``) from the current
  posture to the nodes whose anchored hand lies at the goal, the cost of an edge its joint change
  plus (``hand_weight``) its predicted hand change, then a last posture that the goal node's local
  model puts on the goal;
- the movement (``PlannedReach``, a ``Controller``): first a mental simulation of the greedy
  controller on the model (``PosturePlanner.direct_reaches``); where it gets there, the greedy
  controller moves the arm (the paper's loop, unchanged); otherwise the arm follows the plan's
  postures, re-planning from the observed hand when the hand drifts off the plan's predicted path,
  and the greedy controller makes the final approach (re-planning if it stops short).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.sparse.linalg import cg, spsolve
from scipy.spatial import cKDTree

from .inverse import Controller

__all__ = ["PostureGraph", "Plan", "PosturePlanner", "ellipsoid_overlap_edges", "box_overlap_edges", "neighbour_edges",
           "nearest_edges", "mean_jacobian", "edge_displacements", "integrate_hands", "shortest_paths", "path_to"]

_DEG = math.pi / 180.0
#: Pairs per chunk of the overlap tests (bounds memory: ~ chunk * k * k floats at once).
_CHUNK = 200_000


def _array(x, name, ndim, dtype=float):
    try:
        a = np.ascontiguousarray(x, dtype=dtype)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {type(x).__name__}") from None
    if a.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {a.shape}")
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _unique_pairs(i, j, n) -> np.ndarray:
    """The distinct unordered pairs (i, j), i != j, as sorted rows (min, max) (E, 2)."""
    lo, hi = np.minimum(i, j).astype(np.int64), np.maximum(i, j).astype(np.int64)
    code = np.unique(lo * n + hi)
    return np.stack([code // n, code % n], axis=1)


def _candidate_pairs(centres, radii):
    """Pairs (i < j) whose bounding spheres meet, |c_i - c_j| <= r_i + r_j: each found once, from
    the larger of the two (its KD-tree query of radius 2 r_i holds every smaller partner)."""
    tree = cKDTree(centres)
    hits = tree.query_ball_point(centres, 2.0 * radii, return_sorted=False)
    counts = np.fromiter((len(h) for h in hits), np.int64, count=len(hits))
    i = np.repeat(np.arange(len(centres)), counts)
    j = np.concatenate([np.asarray(h, np.int64) for h in hits]) if counts.sum() else np.zeros(0, np.int64)
    larger = (radii[i] > radii[j]) | ((radii[i] == radii[j]) & (i < j))
    i, j = i[larger], j[larger]
    keep = np.linalg.norm(centres[i] - centres[j], axis=1) <= radii[i] + radii[j]
    return _unique_pairs(i[keep], j[keep], len(centres))


def nearest_edges(points, edges, per_node: int) -> np.ndarray:
    """The edges among ``edges`` that are one of the ``per_node`` shortest at either end: a sparse
    subgraph (same nodes, no new edges) of a dense overlap graph, whose long edges, across a large
    condition, would only carry the local model far from where it holds."""
    p = _array(points, "points", 2)
    e = _edges(edges, len(p))
    if not (isinstance(per_node, (int, np.integer)) and per_node >= 1):
        raise ValueError(f"per_node must be a positive integer, got {per_node!r}")
    length = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    ends = np.concatenate([e[:, 0], e[:, 1]])
    ids = np.concatenate([np.arange(len(e))] * 2)
    order = np.lexsort((np.concatenate([length, length]), ends))  # by node, then by length
    ends, ids = ends[order], ids[order]
    first = np.searchsorted(ends, ends, side="left")
    rank = np.arange(len(ends)) - first
    keep = np.zeros(len(e), bool)
    keep[ids[rank < per_node]] = True
    return e[keep]


def ellipsoid_overlap_edges(centres, axes, candidates=None) -> np.ndarray:
    """Pairs (E, 2), i < j, of ellipsoids that overlap: ellipsoid i is {x : |axes_i (x - c_i)| <= 1}
    (``centres`` (N, k), ``axes`` (N, k, k) invertible; an XCSF condition's diag(1/s) R^T).
    ``candidates`` (P, 2): test only these pairs (default: every pair whose bounding spheres meet).

    Exact, by the distance of a point to an ellipsoid: in the frame where ellipsoid i is the unit
    ball, ellipsoid j is {m + B z : |z| <= 1}; they overlap iff the origin is within distance 1 of it
    (the root of the secular equation, by bisection, for the pairs that neither B's smallest nor its
    largest singular value decides)."""
    c = _array(centres, "centres", 2)
    A = _array(axes, "axes", 3)
    n, k = c.shape
    if A.shape != (n, k, k):
        raise ValueError(f"axes must have shape ({n}, {k}, {k}) to go with centres {c.shape}, got {A.shape}")
    if n < 2:
        return np.zeros((0, 2), np.int64)
    sv = np.linalg.svd(A, compute_uv=False)
    if np.any(sv[:, -1] <= 0):
        raise ValueError("axes must be invertible (every ellipsoid of positive extent)")
    inv = np.linalg.inv(A)
    if candidates is None:
        pairs = _candidate_pairs(c, 1.0 / sv[:, -1])
    else:
        pairs = _edges(candidates, n)
        pairs = _unique_pairs(pairs[:, 0], pairs[:, 1], n)
    keep = np.zeros(len(pairs), bool)
    for s in range(0, len(pairs), _CHUNK):
        i, j = pairs[s:s + _CHUNK].T
        keep[s:s + _CHUNK] = _ellipsoids_meet(A[i], c[j] - c[i], A[i] @ inv[j])
    return pairs[keep]


def _ellipsoids_meet(Ai, dc, B):
    """Whether the unit ball meets {m + B z : |z| <= 1}, m = Ai dc, for each row."""
    m = np.einsum("pab,pb->pa", Ai, dc)
    s2, U = np.linalg.eigh(B @ np.swapaxes(B, 1, 2))  # shape matrix M = U diag(s2) U^T, ascending
    s2 = np.maximum(s2, 1e-300)
    gap = np.linalg.norm(m, axis=1)
    meet = gap - np.sqrt(s2[:, 0]) <= 1.0  # B's inscribed ball reaches the unit ball
    open_ = ~meet & (gap - np.sqrt(s2[:, -1]) <= 1.0)  # not decided by the bounding ball either
    w = -np.einsum("pba,pb->pa", U[open_], m[open_])  # the origin relative to the centre, eigenframe
    s2 = s2[open_]
    inside = np.sum(w * w / s2, axis=1) <= 1.0
    # outside: the closest point of the ellipsoid is s2 w / (s2 + t), t > 0 the root of
    # F(t) = sum (s w / (s2 + t))^2 = 1 (F falls from F(0) > 1 to 0)
    lo = np.zeros(len(w))
    hi = np.sqrt(np.sum(s2 * w * w, axis=1)) + 1e-12
    for _ in range(60):
        t = 0.5 * (lo + hi)
        f = np.sum(s2 * w * w / (s2 + t[:, None]) ** 2, axis=1)
        lo = np.where(f > 1.0, t, lo)
        hi = np.where(f > 1.0, hi, t)
    t = 0.5 * (lo + hi)
    gap2 = np.sum((t[:, None] * w / (s2 + t[:, None])) ** 2, axis=1)
    meet[open_] = inside | (gap2 <= 1.0)
    return meet


def box_overlap_edges(centres, half_widths) -> np.ndarray:
    """Pairs (E, 2), i < j, of axis-parallel boxes {x : |x - c_i| <= h_i} that overlap (XCSF's
    interval conditions)."""
    c = _array(centres, "centres", 2)
    h = _array(half_widths, "half_widths", 2)
    if h.shape != c.shape:
        raise ValueError(f"half_widths must have the shape of centres {c.shape}, got {h.shape}")
    if np.any(h <= 0):
        raise ValueError("half_widths must be positive")
    pairs = _candidate_pairs(c, np.linalg.norm(h, axis=1))
    i, j = pairs.T
    return pairs[np.all(np.abs(c[i] - c[j]) <= h[i] + h[j], axis=1)]


def neighbour_edges(points, k: int = 12) -> np.ndarray:
    """Pairs (E, 2), i < j, joining each point to its ``k`` nearest others (a graph over samples
    that have no regions, e.g. the true-kinematics planner's)."""
    p = _array(points, "points", 2)
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"k must be a positive integer, got {k!r}")
    k = min(int(k), len(p) - 1)
    if k < 1:
        return np.zeros((0, 2), np.int64)
    _, idx = cKDTree(p).query(p, k + 1)
    idx = idx.reshape(len(p), k + 1)
    i = np.repeat(np.arange(len(p)), k + 1)
    j = idx.ravel()
    i, j = i[i != j], j[i != j]  # itself (first, unless a duplicate point is listed before it)
    return _unique_pairs(i, j, len(p))


def edge_displacements(postures_deg, jacobians, edges) -> np.ndarray:
    """Predicted hand change (E, d) along each edge i -> j: the mean of both ends' Jacobians (per
    radian) times the joint change (trapezoidal rule)."""
    i, j = edges.T
    dq = (postures_deg[j] - postures_deg[i]) * _DEG
    return 0.5 * np.einsum("edn,en->ed", jacobians[i] + jacobians[j], dq)


def integrate_hands(postures_deg, jacobians, edges) -> np.ndarray:
    """A hand position per node (N, d), up to one constant per connected component: the least-squares
    fit of h_j - h_i to ``edge_displacements`` over all edges (module docstring), the first node of
    each component at 0."""
    q = _array(postures_deg, "postures_deg", 2)
    J = _array(jacobians, "jacobians", 3)
    e = _edges(edges, len(q))
    if J.shape[0] != len(q) or J.shape[2] != q.shape[1]:
        raise ValueError(f"jacobians must have shape ({len(q)}, d, {q.shape[1]}) to go with postures {q.shape}, "
                         f"got {J.shape}")
    n = len(q)
    rows = np.repeat(np.arange(len(e)), 2)
    D = sparse.csr_matrix((np.tile([-1.0, 1.0], len(e)), (rows, e.ravel())), shape=(len(e), n))
    b = edge_displacements(q, J, e)
    L = (D.T @ D).tocsr()  # the graph Laplacian: the normal equations L h = D^T b
    _, label = csgraph.connected_components(L, directed=False)
    free = np.ones(n, bool)
    free[np.unique(label, return_index=True)[1]] = False  # h = 0 at each component's first node
    h = np.zeros((n, b.shape[1]))
    if free.any():  # symmetric positive definite: conjugate gradients (a sparse LU takes 10x longer)
        A = L[free][:, free].tocsr()
        rhs = np.asarray(D.T @ b)[free]
        jacobi = sparse.diags(1.0 / A.diagonal())
        for c in range(b.shape[1]):
            h[free, c], fail = cg(A, rhs[:, c], rtol=1e-12, atol=0.0, M=jacobi, maxiter=20 * n)
            if fail:
                h[free, c] = spsolve(A.tocsc(), rhs[:, c])
    return h


def _edges(edges, n):
    e = _array(edges, "edges", 2, dtype=np.int64) if len(edges) else np.zeros((0, 2), np.int64)
    if e.shape[1] != 2:
        raise ValueError(f"edges must have shape (E, 2), got {e.shape}")
    if e.size and (e.min() < 0 or e.max() >= n):
        raise ValueError(f"edges must index nodes 0..{n - 1}, got {e.min()}..{e.max()}")
    if np.any(e[:, 0] == e[:, 1]):
        raise ValueError("edges must join two different nodes (a self-loop was given)")
    return e


def shortest_paths(n_nodes: int, edges, costs, source: int) -> tuple[np.ndarray, np.ndarray]:
    """Dijkstra on the undirected graph: (distance (N,) from ``source``, inf where unreachable;
    predecessor (N,), -1 at the source and unreachable nodes). Costs must be non-negative."""
    e = _edges(edges, n_nodes)
    w = _array(costs, "costs", 1)
    if w.shape != (len(e),):
        raise ValueError(f"costs must have one entry per edge ({len(e)}), got shape {w.shape}")
    if np.any(w < 0):
        raise ValueError("costs must be non-negative")
    if not 0 <= source < n_nodes:
        raise ValueError(f"source must be a node index in 0..{n_nodes - 1}, got {source}")
    # csgraph drops explicit zeros: a zero-cost edge is kept at the smallest positive cost
    G = sparse.csr_matrix((np.maximum(w, 1e-300), (e[:, 0], e[:, 1])), shape=(n_nodes, n_nodes))
    dist, pred = csgraph.dijkstra(G, directed=False, indices=int(source), return_predecessors=True)
    return dist, np.where(pred < 0, -1, pred)


def path_to(predecessors, target: int) -> list[int]:
    """The nodes from the source to ``target`` along ``predecessors`` (``shortest_paths``)."""
    path = [int(target)]
    while predecessors[path[-1]] >= 0:
        path.append(int(predecessors[path[-1]]))
        if len(path) > len(predecessors):
            raise ValueError("predecessors contain a cycle")
    return path[::-1]


@dataclass(frozen=True)
class PostureGraph:
    """Nodes (postures in degrees (N, n), local Jacobians per radian (N, d, n)), undirected edges
    (E, 2) and the integrated hand map (N, d; ``integrate_hands``, or the true hand positions)."""

    postures: np.ndarray
    jacobians: np.ndarray
    edges: np.ndarray
    hands: np.ndarray

    @classmethod
    def build(cls, postures_deg, jacobians, edges, hands=None) -> "PostureGraph":
        q = _array(postures_deg, "postures_deg", 2)
        J = _array(jacobians, "jacobians", 3)
        if len(q) < 2:
            raise ValueError(f"a posture graph needs at least 2 nodes, got {len(q)}")
        if J.shape[0] != len(q) or J.shape[2] != q.shape[1] or J.shape[1] not in (2, 3):
            raise ValueError(f"jacobians must have shape ({len(q)}, d, {q.shape[1]}), d = 2 or 3, got {J.shape}")
        e = _edges(edges, len(q))
        h = integrate_hands(q, J, e) if hands is None else _array(hands, "hands", 2)
        if h.shape != (len(q), J.shape[1]):
            raise ValueError(f"hands must have shape ({len(q)}, {J.shape[1]}), got {h.shape}")
        return cls(q, J, e, h)


@dataclass(frozen=True)
class Plan:
    """Postures to pass through in turn (K, n; the last one puts the goal node's predicted hand on
    the goal), the hand predicted at each (K, d), the graph's nodes, its cost, the planning time."""

    postures: np.ndarray
    hands: np.ndarray
    nodes: tuple
    cost: float
    seconds: float


def mean_jacobian(jacobians, numerosity, fitness) -> np.ndarray:
    """The match set's fitness-weighted mean map (numerosity weights if every fitness is 0), as the
    pseudo-inverse controller and XCSF's own prediction weight it."""
    J = np.asarray(jacobians, dtype=float)
    w = np.asarray(fitness, dtype=float)
    if not w.sum() > 0:
        w = np.asarray(numerosity, dtype=float)
    return np.einsum("m,mdn->dn", w / w.sum(), J)


#: What a planner asks of the model at one posture: (J (M, d, n) per radian, numerosity, fitness).
LocalModels = Callable[[np.ndarray], tuple]


class PosturePlanner:
    """Plans a reach over a ``PostureGraph`` (module docstring) and simulates the greedy one.

    ``local_models(posture_deg)``: the model's match set at a posture (what the closed loop hands a
    controller each step); ``greedy``: the controller whose direct movement is simulated (the
    learned pseudo-inverse); ``joint_ranges_deg`` (n, 2): where postures may go; ``radius``: the
    task's success radius (hand units).

    Parameters, and why: ``hand_weight`` = 1, the weight of an edge's predicted hand change against
    its joint change (both in steps: the hand term is scaled by the graph's median ratio of joint
    to hand change), so a plan prefers a short hand path among postures of equal joint distance;
    ``goal_tolerance`` (default 2 ``radius``): nodes whose anchored hand is this close to the goal
    end a plan (the nearest node when none is); ``link`` = 8 nearest nodes join the current posture
    to the graph and anchor the hand map; ``max_correction_deg`` = 10, how far the last posture
    may leave the goal node (the local model's reach); ``patience`` = 30 simulated steps without
    progress end a simulation as 'stalled'.
    """

    def __init__(self, graph: PostureGraph, local_models: LocalModels, greedy: Controller, joint_ranges_deg,
                 radius: float, *, hand_weight: float = 1.0, goal_tolerance: float | None = None, link: int = 8,
                 max_correction_deg: float = 10.0, patience: int = 30):
        if not isinstance(graph, PostureGraph):
            raise TypeError(f"graph must be a PostureGraph, got {type(graph).__name__}")
        ranges = _array(joint_ranges_deg, "joint_ranges_deg", 2)
        n = graph.postures.shape[1]
        if ranges.shape != (n, 2) or np.any(ranges[:, 1] <= ranges[:, 0]):
            raise ValueError(f"joint_ranges_deg must be ({n}, 2) [low, high] rows with low < high, got "
                             f"{ranges.tolist()}")
        for name, v in (("radius", radius), ("hand_weight", hand_weight), ("max_correction_deg", max_correction_deg)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {v!r}")
        if not radius > 0:
            raise ValueError(f"radius must be positive, got {radius!r}")
        if not (isinstance(link, (int, np.integer)) and link >= 1 and isinstance(patience, (int, np.integer))
                and patience >= 1):
            raise ValueError(f"link and patience must be positive integers, got {link!r}, {patience!r}")
        self.graph, self.local_models, self.greedy = graph, local_models, greedy
        self.ranges = ranges
        self.radius = float(radius)
        self.goal_tolerance = 2.0 * self.radius if goal_tolerance is None else float(goal_tolerance)
        self.link = int(min(link, len(graph.postures)))
        self.max_correction_deg = float(max_correction_deg)
        self.patience = int(patience)
        self._span = ranges[:, 1] - ranges[:, 0]
        self._tree = cKDTree((graph.postures - ranges[:, 0]) / self._span)
        i, j = graph.edges.T
        joint = np.linalg.norm(graph.postures[j] - graph.postures[i], axis=1)
        hand = np.linalg.norm(graph.hands[j] - graph.hands[i], axis=1)
        self._ratio = float(np.median(joint) / max(np.median(hand), 1e-300)) if len(joint) else 1.0
        self.hand_weight = float(hand_weight)
        self._costs = joint + self.hand_weight * self._ratio * hand

    def _step_hand(self, q, dq_deg, J=None):
        if J is None:
            J = mean_jacobian(*self.local_models(q))
        return J @ (dq_deg * _DEG)

    def direct_reaches(self, posture_deg, hand, goal, max_steps: int = 1000) -> bool:
        """Whether the greedy controller, run on the model from here (hand predicted by integrating
        the model's hand changes from the observed ``hand``), gets within ``radius`` of ``goal``."""
        q = np.array(posture_deg, dtype=float)
        h = np.array(hand, dtype=float)
        best, since = np.linalg.norm(h - goal), 0
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        for _ in range(int(max_steps)):
            if best <= self.radius:
                return True
            J, num, fit = self.local_models(q)
            if len(J) == 0:
                return False
            u = self.greedy(J, num, fit, q, h, goal)
            q_next = np.clip(q + u, lo, hi)
            if not np.any(q_next != q):
                return False
            h = h + mean_jacobian(J, num, fit) @ ((q_next - q) * _DEG)
            q = q_next
            d = float(np.linalg.norm(h - goal))
            if d < best - 0.01 * self.radius:
                best, since = d, 0
            else:
                best, since = min(best, d), since + 1
                if since >= self.patience:
                    return False
        return best <= self.radius

    def plan(self, posture_deg, hand, goal) -> Plan:
        """The cheapest path through the graph from ``posture_deg`` (hand observed at ``hand``) to a
        posture whose predicted hand is at ``goal`` (module docstring)."""
        t0 = time.perf_counter()
        g = self.graph
        q0 = np.asarray(posture_deg, dtype=float)
        h0 = np.asarray(hand, dtype=float)
        goal = np.asarray(goal, dtype=float)
        n_nodes = len(g.postures)
        _, near = self._tree.query((q0 - self.ranges[:, 0]) / self._span, self.link)
        near = np.atleast_1d(near)
        J0 = mean_jacobian(*self.local_models(q0))
        out = 0.5 * np.einsum("kdn,kn->kd", J0[None] + g.jacobians[near], (g.postures[near] - q0) * _DEG)
        hands = g.hands + np.mean(h0 + out - g.hands[near], axis=0)  # the hand map anchored at the hand
        start_cost = (np.linalg.norm(g.postures[near] - q0, axis=1)
                      + self.hand_weight * self._ratio * np.linalg.norm(out, axis=1))
        edges = np.concatenate([g.edges, np.stack([near, np.full(len(near), n_nodes)], axis=1)])
        dist, pred = shortest_paths(n_nodes + 1, edges, np.concatenate([self._costs, start_cost]), n_nodes)
        dist = dist[:n_nodes]
        err = np.linalg.norm(hands - goal, axis=1)
        ok = np.isfinite(dist)
        close = ok & (err <= self.goal_tolerance)
        if close.any():
            end = int(np.flatnonzero(close)[np.argmin(dist[close])])
        else:
            end = int(np.flatnonzero(ok)[np.argmin(err[ok])])
        nodes = path_to(pred, end)[1:]
        last = self._onto_goal(g.postures[end], g.jacobians[end], goal - hands[end])
        postures = np.concatenate([g.postures[nodes], last[None]])
        predicted = np.concatenate([hands[nodes], goal[None]])
        return Plan(postures, predicted, tuple(nodes), float(dist[end]), time.perf_counter() - t0)

    def _onto_goal(self, q, J, miss):
        """The posture near ``q`` that the local map ``J`` moves by ``miss``: damped least squares,
        at most ``max_correction_deg`` away, inside the ranges."""
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(len(miss)), miss) / _DEG
        size = np.linalg.norm(dq)
        if size > self.max_correction_deg:
            dq *= self.max_correction_deg / size
        return np.clip(q + dq, self.ranges[:, 0], self.ranges[:, 1])
