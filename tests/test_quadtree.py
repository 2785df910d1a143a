"""The array-encoded quadtree: partition, point search, Samet neighbours, conservation, memory."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fluidsim.kernels import quadtree as qt

DIRECTIONS = (qt.EAST, qt.SOUTH, qt.NORTH, qt.WEST)


def leaves_of(nodes):
    out = np.empty(nodes.shape[0], np.int64)
    return out[:qt.collect_leaves(nodes, out)].copy()


def random_tree(n, operations, rng):
    """A tree over n x n cells after random splits of splittable leaves and merges of nodes whose
    children are all leaves; values are random per node."""
    nodes, meta, free = qt.new_tree(n)
    values = np.zeros((2, nodes.shape[0]))
    values[:, qt.ROOT] = rng.uniform(0, 100, 2)
    for op in operations:
        leaves = leaves_of(nodes)
        splittable = [k for k in leaves if qt.can_split(nodes, k)]
        if op < 0.7 and splittable:
            k = splittable[int(op / 0.7 * len(splittable)) % len(splittable)]
            first = qt.split(tuple(qt.Tree(nodes, meta, free)), k, values)
            values[:, first:first + 4] = rng.uniform(0, 100, (2, 4))
        else:
            parents = sorted({int(nodes[k, qt.PARENT]) for k in leaves if nodes[k, qt.PARENT] >= 0})
            parents = [p for p in parents if all(nodes[nodes[p, qt.CHILD] + q, qt.CHILD] == qt.LEAF for q in range(4))]
            if parents:
                qt.merge(tuple(qt.Tree(nodes, meta, free)), parents[int(op * 7919) % len(parents)], values)
    return nodes, meta, free, values


def brute_neighbours(nodes, leaves, s, direction, n):
    """Leaves sharing a face segment of positive length with s on that side, or border cells."""
    i0, i1, j0, j1 = nodes[s, :4]
    base = nodes.shape[0]
    if direction == qt.EAST and i1 == n or direction == qt.WEST and i0 == 0:
        return {base + direction * n + j for j in range(j0, j1)}
    if direction == qt.NORTH and j1 == n or direction == qt.SOUTH and j0 == 0:
        return {base + direction * n + i for i in range(i0, i1)}
    found = set()
    for t in leaves:
        a0, a1, b0, b1 = nodes[t, :4]
        if direction == qt.EAST:
            touch = a0 == i1 and min(b1, j1) > max(b0, j0)
        elif direction == qt.WEST:
            touch = a1 == i0 and min(b1, j1) > max(b0, j0)
        elif direction == qt.NORTH:
            touch = b0 == j1 and min(a1, i1) > max(a0, i0)
        else:
            touch = b1 == j0 and min(a1, i1) > max(a0, i0)
        if touch:
            found.add(int(t))
    return found


SIZES = st.sampled_from([1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 24, 31, 32])
OPERATIONS = st.lists(st.floats(0, 1, exclude_max=True), min_size=0, max_size=60)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=SIZES, operations=OPERATIONS, seed=st.integers(0, 1000))
def test_leaves_partition_the_domain_and_point_search_finds_the_containing_leaf(n, operations, seed):
    nodes, _, _, _ = random_tree(n, operations, np.random.default_rng(seed))
    leaves = leaves_of(nodes)
    cover = np.zeros((n, n), int)
    for k in leaves:
        i0, i1, j0, j1 = nodes[k, :4]
        cover[j0:j1, i0:i1] += 1
    assert (cover == 1).all()  # every cell in exactly one leaf
    assert sum(qt.area(nodes, k) for k in leaves) == n * n
    for j in range(n):
        for i in range(n):
            k = qt.locate(nodes, i, j)
            assert nodes[k, qt.CHILD] == qt.LEAF
            assert nodes[k, qt.I0] <= i < nodes[k, qt.I1] and nodes[k, qt.J0] <= j < nodes[k, qt.J1]
    keys = [(nodes[k, qt.J0], nodes[k, qt.I0]) for k in leaves]
    assert keys == sorted(keys)  # row-major


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=SIZES, operations=OPERATIONS, seed=st.integers(0, 1000))
def test_samet_neighbours_equal_brute_force_adjacency_border_nodes_included(n, operations, seed):
    nodes, _, _, _ = random_tree(n, operations, np.random.default_rng(seed))
    leaves = leaves_of(nodes)
    out = np.empty(4 * n + 4, np.int64)
    stack = np.empty(qt.STACK_SIZE, np.int64)
    for s in leaves:
        for direction in DIRECTIONS:
            count = qt.face_neighbours(nodes, s, direction, nodes.shape[0], out, stack)
            found = [int(v) for v in out[:count]]
            assert len(found) == len(set(found))
            assert set(found) == brute_neighbours(nodes, leaves, s, direction, n), (int(s), direction)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=SIZES, operations=OPERATIONS, seed=st.integers(0, 1000))
def test_the_cell_map_gives_samets_faces_in_samets_order(n, operations, seed):
    """lookup: cell-map reads each leaf's neighbours off a map of the leaf over every finest cell:
    the CSR faces (ids, weights, lengths, directions, border map) equal Samet's exactly, in the
    same order, on random (ungraded) trees of any size, and the map holds each leaf's position."""
    nodes, _, _, _ = random_tree(n, operations, np.random.default_rng(seed))
    _assert_map_faces_equal_samets(nodes, n)


@pytest.mark.parametrize("n,merges", [(16, 0), (16, 9), (24, 20), (32, 40)])
def test_the_cell_maps_fast_path_among_finest_cells_gives_samets_faces(n, merges):
    """build_faces writes an interior finest cell among finest cells as the grid's stencil
    straight from the map: on fully refined trees with some sibling sets merged (so that fast
    and general leaves mix), the faces still equal Samet's exactly."""
    nodes, meta, free = qt.new_tree(n)
    values = np.zeros((1, nodes.shape[0]))
    qt.refine_all(tuple(qt.Tree(nodes, meta, free)), values, np.int64(64))
    rng = np.random.default_rng(n + merges)
    for _ in range(merges):
        leaves = leaves_of(nodes)
        parents = sorted({int(nodes[k, qt.PARENT]) for k in leaves if nodes[k, qt.PARENT] >= 0})
        parents = [p for p in parents if all(nodes[nodes[p, qt.CHILD] + q, qt.CHILD] == qt.LEAF for q in range(4))]
        qt.merge(tuple(qt.Tree(nodes, meta, free)), parents[rng.integers(len(parents))], values)
    _assert_map_faces_equal_samets(nodes, n)


def _assert_map_faces_equal_samets(nodes, n):
    capacity = nodes.shape[0]
    leaves = np.zeros(n * n, qt.INDEX)  # the solver's types: the signatures it compiles
    count = qt.collect_leaves(nodes, leaves)
    built = {}
    for use_map in (False, True):
        arrays = {"offsets": np.zeros(n * n + 1, qt.INDEX), "ids": np.zeros(4 * n * n + 4 * n + 16, qt.INDEX),
                  "weight": np.zeros(4 * n * n + 4 * n + 16), "length": np.zeros(4 * n * n + 4 * n + 16),
                  "direction": np.zeros(4 * n * n + 4 * n + 16, np.int8), "border_leaf": np.zeros(4 * n, qt.INDEX),
                  "position_of": np.zeros(capacity, qt.INDEX), "boxes": np.zeros((n * n, 4), np.int64),
                  "leaf_at": np.full((n, n), np.iinfo(qt.INDEX).max, qt.INDEX), "areas": np.zeros(n * n), "weight_sums": np.zeros(n * n),
                  "stencil": np.zeros(n * n, np.int8), "centres": np.zeros((2, n * n))}
        geometry = qt.Leaves(leaves, *(arrays[k] for k in ("position_of", "boxes", "centres", "areas", "weight_sums",
                                                             "leaf_at", "border_leaf")))
        faces = qt.build_faces[use_map](nodes, count, capacity, tuple(geometry),
                               tuple(qt.Faces(*(arrays[k] for k in ("offsets", "ids", "weight", "length", "direction",
                                                                   "stencil")))))
        built[use_map] = (faces, arrays)
    assert built[False][0] == built[True][0]
    for name in ("offsets", "ids", "weight", "length", "direction", "border_leaf", "boxes", "areas", "weight_sums", "stencil",
                 "centres"):
        assert np.array_equal(built[False][1][name], built[True][1][name]), name
    leaf_at = built[True][1]["leaf_at"]
    for position in range(count):
        k = leaves[position]
        assert (leaf_at[nodes[k, qt.J0]:nodes[k, qt.J1], nodes[k, qt.I0]:nodes[k, qt.I1]] == position).all()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=SIZES, operations=OPERATIONS, seed=st.integers(0, 1000))
def test_split_and_merge_conserve_every_fields_integral(n, operations, seed):
    rng = np.random.default_rng(seed)
    nodes, meta, free, values = random_tree(n, operations, rng)

    def integrals():
        return [sum(qt.area(nodes, k) * values[f, k] for k in leaves_of(nodes)) for f in range(2)]

    before = integrals()
    for k in leaves_of(nodes):  # refine every splittable leaf once: copies, exact
        if qt.can_split(nodes, k):
            qt.split(tuple(qt.Tree(nodes, meta, free)), k, values)
    np.testing.assert_allclose(integrals(), before, rtol=1e-14)  # copies: only summation rounding
    parents = {int(nodes[k, qt.PARENT]) for k in leaves_of(nodes) if nodes[k, qt.PARENT] >= 0}
    for p in parents:  # merge every node whose children are all leaves: area-weighted means
        if all(nodes[nodes[p, qt.CHILD] + q, qt.CHILD] == qt.LEAF for q in range(4)):
            qt.merge(tuple(qt.Tree(nodes, meta, free)), p, values)
    np.testing.assert_allclose(integrals(), before, rtol=1e-12)


@pytest.mark.parametrize("n", [32, 96, 112])
def test_refining_fully_gives_the_uniform_grid_and_cycles_reuse_memory(n):
    nodes, meta, free = qt.new_tree(n)
    values = np.zeros((1, nodes.shape[0]))
    high_water = []
    for _ in range(3):
        changed = True
        while changed:  # refine everything to 1 x 1 cells
            changed = False
            for k in leaves_of(nodes):
                if qt.can_split(nodes, k):
                    qt.split(tuple(qt.Tree(nodes, meta, free)), k, values)
                    changed = True
        leaves = leaves_of(nodes)
        assert len(leaves) == n * n and all(qt.area(nodes, k) == 1 for k in leaves)
        assert [(nodes[k, qt.J0], nodes[k, qt.I0]) for k in leaves] == [(j, i) for j in range(n) for i in range(n)]
        high_water.append(int(meta[qt.META_BLOCKS]))
        while nodes[qt.ROOT, qt.CHILD] != qt.LEAF:  # coarsen everything back to the root
            for k in leaves_of(nodes):
                p = nodes[k, qt.PARENT]
                if p >= 0 and nodes[p, qt.CHILD] != qt.LEAF and all(
                        nodes[nodes[p, qt.CHILD] + q, qt.CHILD] == qt.LEAF for q in range(4)):
                    qt.merge(tuple(qt.Tree(nodes, meta, free)), p, values)
        assert meta[qt.META_FREE] == meta[qt.META_BLOCKS]
    assert high_water[0] == high_water[1] == high_water[2] <= qt.max_internal_nodes(n)


def lattice_by_definition(x, low, high, n):
    """The back-trace's lattice on one axis, as defined: the leaf's centre and the point one leaf
    width below or above it, whichever pair brackets x; their Stam grid indices, the ghosts 0 and
    n + 1 beyond the walls; and x's weight towards the upper point (float32 arithmetic)."""
    f = np.float32
    width = f(high - low)
    centre = f(0.5) * f(low + high) + f(0.5)
    lower = centre if x >= centre else centre - width
    upper = lower + width
    a = 0 if lower < 0.5 else int(lower - f(0.5)) + 1
    b = n + 1 if upper > n + 0.5 else int(upper - f(0.5)) + 1
    return a, b, (x - lower) / width


@settings(max_examples=300, deadline=None)
@given(n=st.sampled_from([1, 2, 3, 7, 12, 16, 96, 112]), data=st.data())
def test_the_branch_free_lattice_is_the_lattice_bit_for_bit(n, data):
    """_lattice takes floor(x) for finest leaves and max/min clamps for wider ones instead of the
    definition's branches: every leaf of a power-of-two or odd split, every traced point in
    [0.5, n + 0.5] (walls and centres included), gives the same indices and the same weight."""
    width = data.draw(st.integers(1, n))
    low = data.draw(st.integers(0, n - width))
    # the leaf holds [low + 0.5, low + width + 0.5) in Stam units, and the wall's x = n + 0.5
    edges = [low + 0.5, 0.5 * (2 * low + width) + 0.5] + ([n + 0.5] if low + width == n else [])
    inside = st.floats(low + 0.5, low + width + 0.5, exclude_max=True, width=32)
    x = np.float32(data.draw(st.one_of(st.sampled_from(edges), inside)))
    got = qt._lattice(x, np.int64(low), np.int64(low + width), np.int64(n), np.float32)
    want = lattice_by_definition(x, low, low + width, n)
    assert got[:2] == want[:2]
    assert np.float32(got[2]) == np.float32(want[2])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=SIZES, operations=OPERATIONS, seed=st.integers(0, 1000))
def test_an_adaptations_relisted_leaves_are_a_walk_of_the_changed_tree(n, operations, seed):
    """apply_adaptation lists the new leaves from the old list and the marks (kept order, split
    children above their parent's bottom row sorted and merged in): on random trees, sizes that
    are not powers of two included, after random splits and merges, the list is exactly
    collect_leaves' row-major walk of the changed tree."""
    rng = np.random.default_rng(seed)
    nodes, meta, free, values = random_tree(n, operations, rng)
    leaves = np.zeros(n * n, qt.INDEX)
    count = qt.collect_leaves(nodes, leaves)
    position = {int(k): p for p, k in enumerate(leaves[:count])}
    boxes = np.array([[nodes[k, qt.I0], nodes[k, qt.I1], nodes[k, qt.J0], nodes[k, qt.J1]] for k in leaves[:count]],
                     np.int64)
    delta = np.zeros(count, np.int8)
    for p, k in enumerate(leaves[:count]):
        if qt.can_split(nodes, k) and rng.uniform() < 0.3:
            delta[p] = 1
    parents = {int(nodes[k, qt.PARENT]) for k in leaves[:count] if nodes[k, qt.PARENT] >= 0}
    for parent in sorted(parents):
        children = [nodes[parent, qt.CHILD] + q for q in range(4)]
        real = [c for c in children if qt.area(nodes, c) > 0]
        if all(nodes[c, qt.CHILD] == qt.LEAF for c in children) and all(delta[position[c]] == 0 for c in real) \
                and rng.uniform() < 0.5:
            delta[[position[c] for c in real]] = -1
    merges, splits, listed = qt.apply_adaptation(tuple(qt.Tree(nodes, meta, free)), values, leaves, count, delta, boxes, leaves)
    assert splits == int((delta == 1).sum())
    walked = np.zeros(n * n, qt.INDEX)
    assert qt.collect_leaves(nodes, walked) == listed
    assert np.array_equal(walked[:listed], leaves[:listed])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_set_border_writes_stams_rules_on_every_slot_signed_zeros_included(dtype):
    """set_border's branch-free slots (s * leaf + c, design notes 113) against Stam's rules
    written out in numpy: a copy, a reflection of the normal component, a lid box's two
    reflections and the lid's 2 - u at the north wall, corners averaged; byte for byte, so a
    negated zero stays -0.0. border_leaf longer than 4 n (a coarse multigrid level's is sized for
    the finest side) is read only over its first 4 n."""
    from fluidsim.kernels.boundaries import LID_X, NO_SLIP_Y, SCALAR, X_COMPONENT, Y_COMPONENT

    rng = np.random.default_rng(3)
    for n, spare in ((1, 0), (4, 0), (8, 4), (16, 0)):
        base = n * n
        for b in (SCALAR, X_COMPONENT, Y_COMPONENT, LID_X, NO_SLIP_Y):
            x = rng.standard_normal(base + 4 * n + 4).astype(dtype)
            x[rng.random(x.shape) < 0.3] = 0.0
            x[rng.random(x.shape) < 0.3] = -0.0
            border_leaf = rng.integers(0, base, 4 * (n + spare)).astype(qt.INDEX)
            expected = x.copy()
            for direction in range(4):
                value = x[border_leaf[direction * n:(direction + 1) * n]]
                normal_x = direction in (qt.EAST, qt.WEST)
                if b in (LID_X, NO_SLIP_Y):
                    value = dtype(2.0) - value if b == LID_X and direction == qt.NORTH else -value
                elif (b == X_COMPONENT and normal_x) or (b == Y_COMPONENT and not normal_x):
                    value = -value
                expected[base + direction * n:base + (direction + 1) * n] = value
            west, south, east, north = (base + d * n for d in (qt.WEST, qt.SOUTH, qt.EAST, qt.NORTH))
            corner = base + 4 * n
            half = dtype(0.5)
            expected[corner + qt.CORNER_SW] = half * (expected[west] + expected[south])
            expected[corner + qt.CORNER_NW] = half * (expected[north] + expected[west + n - 1])
            expected[corner + qt.CORNER_SE] = half * (expected[south + n - 1] + expected[east])
            expected[corner + qt.CORNER_NE] = half * (expected[north + n - 1] + expected[east + n - 1])
            got = x.copy()
            qt.set_border(np.int64(b), got, np.int64(n), np.int64(base), border_leaf)
            assert got.tobytes() == expected.tobytes(), (n, b)
