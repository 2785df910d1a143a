"""Sources and sinks of Stam's stable fluids: what a scene adds to or removes from a field each
step, element by element (any shape, contiguous: the grid's (n+2)^2 and the quadtree's rows)."""
from ._jit import jit


@jit
def add_source(x, source, dt):
    """Stam's add_source: x += dt * source, element by element (any shape, contiguous)."""
    flat = x.reshape(-1)
    rate = source.reshape(-1)
    for k in range(flat.shape[0]):
        flat[k] += dt * rate[k]


@jit
def decay(x, rate, dt):
    """A sink: x *= max(0, 1 - dt * rate), element by element (the same shape as add_source's)."""
    flat = x.reshape(-1)
    k_rate = rate.reshape(-1)
    zero = x.dtype.type(0.0)
    one = x.dtype.type(1.0)
    for k in range(flat.shape[0]):
        keep = one - dt * k_rate[k]
        flat[k] *= keep if keep > zero else zero


@jit
def clamp_share(part, whole):
    """0 <= part <= whole, cell by cell (a second fluid's dye within its density): what a
    nonlinear limiter applied to each field alone (MacCormack's) does not keep."""
    zero = part.dtype.type(0.0)
    flat = part.reshape(-1)
    limit = whole.reshape(-1)
    for k in range(flat.shape[0]):  # any shape, contiguous (the grid's (n+2)^2, the quadtree's rows)
        value = flat[k]
        if value < zero:
            value = zero
        if value > limit[k]:
            value = limit[k]
        flat[k] = value
