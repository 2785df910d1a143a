"""D2Q9 lattice-Boltzmann kernels: TRT collision and pull streaming with bounce-back.

Distributions are ``f[i, y, x]`` on the side x side cell centres of the unit box (node (y, x)
at ((x + 0.5) / side, (y + 0.5) / side)), so a wall lies half-way between the last node and
the next, where halfway bounce-back puts it. Kernels use fluidsim's decorators (its flags and
its cache folder); fluidsim's cache tag hashes this file because the AlgorithmSpec names it.
"""
import numpy as np
from numba import prange

from fluidsim.kernels._jit import jit, jit_parallel

CX = np.array([0, 1, 0, -1, 0, 1, -1, -1, 1], dtype=np.int64)
CY = np.array([0, 0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)
W = np.array([4 / 9, 1 / 9, 1 / 9, 1 / 9, 1 / 9, 1 / 36, 1 / 36, 1 / 36, 1 / 36])
OPPOSITE = np.array([0, 3, 4, 1, 2, 7, 8, 5, 6], dtype=np.int64)


@jit
def equilibrium(rho, ux, uy, f):
    """f[i] <- the second-order Maxwell-Boltzmann equilibrium of (rho, ux, uy) at every node."""
    side_y, side_x = rho.shape
    for y in range(side_y):
        for x in range(side_x):
            r, u, v = rho[y, x], ux[y, x], uy[y, x]
            usq = 1.5 * (u * u + v * v)
            for i in range(9):
                cu = 3.0 * (CX[i] * u + CY[i] * v)
                f[i, y, x] = W[i] * r * (1.0 + cu + 0.5 * cu * cu - usq)


@jit
def node_moments(f, y, x):
    """(rho, rho ux, rho uy) of node (y, x) in lattice units."""
    r = 0.0
    mx = 0.0
    my = 0.0
    for i in range(9):
        fi = f[i, y, x]
        r += fi
        mx += CX[i] * fi
        my += CY[i] * fi
    return r, mx, my


@jit_parallel
def collide(f, omega_plus, omega_minus):
    """TRT collision in place: the symmetric part of each pair (i, opposite i) relaxes at
    omega_plus (which sets the viscosity), the antisymmetric part at omega_minus."""
    side_y, side_x = f.shape[1], f.shape[2]
    for y in prange(side_y):
        for x in range(side_x):
            r, mx, my = node_moments(f, y, x)
            u, v = mx / r, my / r
            usq = 1.5 * (u * u + v * v)
            # rest population: symmetric only
            eq0 = W[0] * r * (1.0 - usq)
            f[0, y, x] = f[0, y, x] - omega_plus * (f[0, y, x] - eq0)
            for i in (1, 2, 5, 6):  # each pair once: (1, 3), (2, 4), (5, 7), (6, 8)
                j = OPPOSITE[i]
                cu = 3.0 * (CX[i] * u + CY[i] * v)
                sym_eq = W[i] * r * (1.0 + 0.5 * cu * cu - usq)
                anti_eq = W[i] * r * cu
                fi, fj = f[i, y, x], f[j, y, x]
                sym = 0.5 * (fi + fj) - sym_eq
                anti = 0.5 * (fi - fj) - anti_eq
                f[i, y, x] = fi - omega_plus * sym - omega_minus * anti
                f[j, y, x] = fj - omega_plus * sym + omega_minus * anti


@jit_parallel
def stream(f, g, periodic, lid_speed):
    """g[i, y, x] <- f[i] at the node the population came from (y - cy, x - cx). In a periodic
    box it wraps round; otherwise a population that would come from beyond a wall is the node's
    own opposite one, reflected (halfway bounce-back), plus 6 w_i (c_i . u_wall) where the wall
    is the top one, sliding at ``lid_speed`` (lattice units; Ladd's moving wall, rho_wall = 1)."""
    side_y, side_x = f.shape[1], f.shape[2]
    for y in prange(side_y):
        for i in range(9):
            sy = y - CY[i]
            for x in range(side_x):
                sx = x - CX[i]
                if periodic:
                    g[i, y, x] = f[i, sy % side_y, sx % side_x]
                elif 0 <= sy < side_y and 0 <= sx < side_x:
                    g[i, y, x] = f[i, sy, sx]
                else:
                    value = f[OPPOSITE[i], y, x]
                    if sy >= side_y:  # from above the lid
                        value += 6.0 * W[i] * CX[i] * lid_speed
                    g[i, y, x] = value


@jit
def moments(f, rho, ux, uy):
    """rho, and the velocity (ux, uy) in lattice units, of every node."""
    side_y, side_x = f.shape[1], f.shape[2]
    for y in range(side_y):
        for x in range(side_x):
            r, mx, my = node_moments(f, y, x)
            rho[y, x] = r
            ux[y, x] = mx / r
            uy[y, x] = my / r
