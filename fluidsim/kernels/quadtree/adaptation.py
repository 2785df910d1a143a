"""Adaptation: decide on the current tree, then change it once.

A frame's adaptation marks every leaf with delta = +1 (split), -1 (merge into its parent; all
four siblings carry it) or 0, from the current tree and its faces (mark_adaptation), optionally
balances the marks (2:1 grading, balance_marks), then applies them (apply_adaptation): one
rebuild of the faces per frame that changed.
"""
import numpy as np

from .._jit import jit
from .layout import (
    ACTIVITY, A_COARSEN_THRESHOLD, A_CRITERION, A_DENSITY_TOLERANCE, A_KEEP_ROWS, A_MAX_LEVEL, A_REFINE_THRESHOLD,
    A_VELOCITY_TOLERANCE, CHILD, DENSITY, F_IDS, F_OFFSETS, F_STENCIL, I0, I1, J0, LEAF, LEVEL, L_LEAVES,
    L_POSITION_OF, PARENT, ROOT, SPREAD, T_NODES, U, V,
)
from .tree import area, may_split, merge, split


@jit
def _rows_uniform(nodes, values, keep_rows, first, position_of):
    """Do the non-empty children from ``first`` agree in every keep row (source rates)?"""
    for r in keep_rows:
        seen = False
        reference = values[r, 0]
        for q in range(4):
            if area(nodes, first + q) > 0:
                value = values[r, position_of[first + q]]
                if not seen:
                    seen = True
                    reference = value
                elif value != reference:
                    return False
    return True


@jit
def _judged_by(nodes, k):
    """The first non-empty child of k's parent: the leaf that judges the sibling set (an empty
    child of a degenerate split is not a leaf of the partition), or -1 at the root."""
    parent = nodes[k, PARENT]
    if parent < 0:
        return -1
    first = nodes[parent, CHILD]
    for q in range(4):
        if area(nodes, first + q) > 0:
            return first + q
    return -1


@jit
def _active(values, k, density_level, velocity_level, keep_rows):
    """Is there fluid at slot k (|d| above density_level), motion (|u| or |v| above
    velocity_level), or a source (a nonzero rate)?"""
    if abs(values[DENSITY, k]) > density_level or abs(values[U, k]) > velocity_level or abs(values[V, k]) > velocity_level:
        return True
    for r in keep_rows:
        if values[r, k] != 0:
            return True
    return False


@jit
def mark_adaptation(nodes, values, count, geometry, faces, rule, hot, delta):
    """Fill delta[position] for every leaf from the current tree; returns the marks made.

    SPREAD (the essay's): split a leaf when the density spread over it and its face neighbours
    exceeds refine_threshold; merge four leaf siblings whose density spread is below
    coarsen_threshold. ACTIVITY: a leaf is hot when it or a face neighbour is active (density
    above density_tolerance x max |d|, a velocity component above velocity_tolerance x the
    largest, or a source); hot leaves split, and four leaf siblings none of which is hot merge.
    Either way no sibling set merges if one of them splits or their source rates differ, so a
    source keeps its resolution and its integral. No leaf splits below ``max_level``. values,
    hot and delta are in position space; ``geometry`` is a layout.Leaves, ``faces`` a
    layout.Faces, ``rule`` a layout.Adaptation.
    """
    leaves, position_of = geometry[L_LEAVES], geometry[L_POSITION_OF]
    offsets, ids, stencil = faces[F_OFFSETS], faces[F_IDS], faces[F_STENCIL]
    criterion, coarsen_threshold, refine_threshold = rule[A_CRITERION], rule[A_COARSEN_THRESHOLD], rule[A_REFINE_THRESHOLD]
    density_tolerance, velocity_tolerance = rule[A_DENSITY_TOLERANCE], rule[A_VELOCITY_TOLERANCE]
    keep_rows, max_level = rule[A_KEEP_ROWS], rule[A_MAX_LEVEL]
    density_level = 0.0
    velocity_level = 0.0
    if criterion == ACTIVITY:
        for i in range(count):
            density_level = max(density_level, abs(values[DENSITY, i]))
            velocity_level = max(velocity_level, abs(values[U, i]), abs(values[V, i]))
        density_level *= density_tolerance
        velocity_level *= velocity_tolerance
    active = np.zeros(count if criterion == ACTIVITY else 0, np.bool_)  # each leaf judged once, not per face
    if criterion == ACTIVITY:
        for i in range(count):
            active[i] = _active(values, i, density_level, velocity_level, keep_rows)
    for i in range(count):
        if criterion == ACTIVITY:
            flag = active[i]
            for f in range(offsets[i], offsets[i + 1]):
                t = ids[f]
                if not flag and t < count:
                    flag = active[t]
        else:
            low = values[DENSITY, i]
            high = values[DENSITY, i]
            f0 = offsets[i]
            if stencil[i] != 0:  # four faces (build_faces' codes): unrolled
                e, s, nn, w = values[DENSITY, ids[f0]], values[DENSITY, ids[f0 + 1]], values[DENSITY, ids[f0 + 2]], values[DENSITY, ids[f0 + 3]]
                low = min(low, min(min(e, s), min(nn, w)))
                high = max(high, max(max(e, s), max(nn, w)))
            else:
                for f in range(f0, offsets[i + 1]):
                    value = values[DENSITY, ids[f]]  # ghost slots hold copies of the leaf along them
                    low = min(low, value)
                    high = max(high, value)
            flag = high - low > refine_threshold
        hot[i] = flag
        delta[i] = 1 if flag and may_split(nodes, leaves[i], max_level) else 0
    marks = 0
    n = nodes[ROOT, I1]
    halves_evenly = n & (n - 1) == 0  # a power of two: no split makes an empty child
    for i in range(count):
        k = leaves[i]
        if delta[i] == 1:
            marks += 1
        # a sibling set is judged once, by its first non-empty child (_judged_by), found from k's
        # place in its block (blocks start at 1 + 4b) without reading the parent
        if k == ROOT:
            continue
        q = (k - 1) % 4
        if halves_evenly:
            if q != 0:
                continue
        else:
            judge = True
            for r in range(q):
                if area(nodes, k - q + r) > 0:
                    judge = False
            if not judge:
                continue
        first = k - q  # the block of k (its parent's children)
        ok = True
        low = np.inf
        high = -np.inf
        for q in range(4):
            c = first + q
            if nodes[c, CHILD] != LEAF:
                ok = False
                break
            if area(nodes, c) > 0:
                pc = position_of[c]
                if delta[pc] == 1 or (criterion == ACTIVITY and hot[pc]):
                    ok = False
                    break
                low = min(low, values[DENSITY, pc])
                high = max(high, values[DENSITY, pc])
        if ok and criterion == SPREAD and not high - low < coarsen_threshold:
            ok = False
        if ok and _rows_uniform(nodes, values, keep_rows, first, position_of):
            for q in range(4):
                if area(nodes, first + q) > 0:
                    delta[position_of[first + q]] = -1
            marks += 1
    return marks


@jit
def balance_marks(nodes, count, geometry, faces, max_level, delta):
    """Raise marks until no two face neighbours end more than one level apart (2:1 grading):
    a neighbour that would end two levels coarser splits instead, or its merge is cancelled.
    Marks only rise, each leaf by one level at most, so this ends; if the tree was graded it
    stays graded (new levels are uniform over each old leaf, so old faces decide). A work list
    re-examines only leaves whose mark rose: O(faces) in all. Returns the marks raised."""
    leaves, position_of, offsets, ids = geometry[L_LEAVES], geometry[L_POSITION_OF], faces[F_OFFSETS], faces[F_IDS]
    pending = np.empty(count, np.int64)  # a leaf waits at most once at a time (queued)
    queued = np.ones(count, np.bool_)
    top = 0
    for i in range(count - 1, -1, -1):
        pending[top] = i
        top += 1
    raised = 0
    while top > 0:
        top -= 1
        i = pending[top]
        queued[i] = False
        level = nodes[leaves[i], LEVEL] + delta[i]
        for f in range(offsets[i], offsets[i + 1]):
            t = ids[f]
            if t >= count:
                continue
            while level - (nodes[leaves[t], LEVEL] + delta[t]) > 1:  # t would end 2 levels coarser
                if delta[t] == -1:  # cancel the merge of t's sibling set (t may still need a split)
                    first = nodes[nodes[leaves[t], PARENT], CHILD]
                    for q in range(4):
                        if area(nodes, first + q) > 0:
                            sibling = position_of[first + q]
                            delta[sibling] = 0
                            if not queued[sibling]:
                                queued[sibling] = True
                                pending[top] = sibling
                                top += 1
                elif delta[t] == 0 and may_split(nodes, leaves[t], max_level):
                    delta[t] = 1
                    if not queued[t]:
                        queued[t] = True
                        pending[top] = t
                        top += 1
                else:
                    break  # cannot rise further (a finest leaf, or at max_level)
                raised += 1
    return raised


@jit
def apply_adaptation(tree, values, leaves, count, delta, boxes, relisted):
    """Merge the marked sibling sets, then split the marked leaves (reusing the freed blocks).
    values are in node space. The new leaves go into ``relisted`` in row-major order, built from
    the old ones (``leaves``, their cells ``boxes``) changed only where marked, with no walk of
    the tree and no sort of the whole list. Returns (merges, splits, the new leaf count).

    Row-major order is by lower-left cell (row, then column), and a change keeps most of it: a
    merged parent has its judge's lower-left cell (the first non-empty child), and a split
    leaf's children in its own bottom row follow one another from its lower-left cell, so the
    old list with each judge replaced by its parent, the other merged siblings dropped, and
    each split leaf replaced by its bottom-row children is still in order. Only the split
    children in a higher row (two per split) are sorted, then merged in: O(leaves + s log s)
    for s splits, reading the old list and its boxes in order. ``tree`` is a layout.Tree."""
    nodes = tree[T_NODES]
    n = nodes[ROOT, I1]
    marked = 0
    for i in range(count):
        if delta[i] == 1:
            marked += 1
    kept = np.empty(count + marked, np.int64)  # the old order, two slots per split leaf (-1: empty)
    kept_key = np.empty(count + marked, np.int64)  # lower-left cell, row * n + column
    split_at = np.empty(marked, np.int64)  # the first of each split leaf's two slots in kept
    m = 0
    merges = 0
    splits = 0
    for i in range(count):
        k = leaves[i]
        if delta[i] == -1:
            if _judged_by(nodes, k) == k:
                parent = nodes[k, PARENT]
                merge(tree, parent, values)
                merges += 1
                kept[m], kept_key[m] = parent, boxes[i, J0] * n + boxes[i, I0]
                m += 1
        elif delta[i] == 0:
            kept[m], kept_key[m] = k, boxes[i, J0] * n + boxes[i, I0]
            m += 1
        else:
            kept[m], kept[m + 1] = -1, -1
            split_at[splits] = m
            splits += 1
            m += 2
    raised = np.empty(2 * marked, np.int64)  # split children above their parent's bottom row
    raised_key = np.empty(2 * marked, np.int64)
    r = 0
    done = 0
    for i in range(count):
        if delta[i] == 1:
            first = split(tree, leaves[i], values)
            slot = split_at[done]
            done += 1
            for q in range(4):
                c = first + q
                if area(nodes, c) > 0:
                    key = nodes[c, J0] * n + nodes[c, I0]
                    if nodes[c, J0] == boxes[i, J0]:
                        kept[slot], kept_key[slot] = c, key
                        slot += 1
                    else:
                        raised[r], raised_key[r] = c, key
                        r += 1
    order = np.argsort(raised_key[:r])
    listed = 0
    b = 0
    for a in range(m):
        if kept[a] < 0:
            continue
        while b < r and raised_key[order[b]] < kept_key[a]:
            relisted[listed] = raised[order[b]]
            listed += 1
            b += 1
        relisted[listed] = kept[a]
        listed += 1
    while b < r:
        relisted[listed] = raised[order[b]]
        listed += 1
        b += 1
    return merges, splits, listed

