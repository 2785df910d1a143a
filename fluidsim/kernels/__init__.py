"""Pure ``@njit`` kernels: numpy arrays and scalars in, arrays written in place. No I/O."""
