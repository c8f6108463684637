"""Plain-float kernels of the per-step path, unrolled for one state size.

For a state of a few floats, float arithmetic with every index written out beats numpy, whose
fixed cost per call is that of dozens of float operations (measured in
docs/design/simulation.md). Each kernel is generated once per size, as `dataclasses` generates
its methods, and cached. Sums run left to right in IEEE double, so the results do not depend on
the BLAS build; a numpy product may fuse or reorder the same sums, so the two differ by
rounding only.
"""

import functools
from collections.abc import Callable, Sequence

#: f(rows, z) -> Φ z + γ, for the rows [Φᵢ γᵢ] one after the other (`transition.Transition`).
AffineKernel = Callable[[Sequence[float], Sequence[float]], tuple[float, ...]]
#: f(shape, z) -> (q, q̇, shape·q, shape·q̇) for z = [q, q̇].
ReadoutKernel = Callable[
    [Sequence[float], Sequence[float]], tuple[list[float], list[float], float, float]
]


def _compile(lines: list[str]) -> object:
    """Return the function `kernel` that `lines` define (generated from sizes only)."""
    namespace: dict[str, object] = {}
    exec('\n'.join(lines) + '\n', namespace)  # noqa: S102  # no outside input in the source
    return namespace['kernel']


def _names(prefix: str, count: int) -> str:
    return ', '.join(f'{prefix}{index}' for index in range(count))


@functools.cache
def affine_kernel(size: int) -> AffineKernel:
    """Return ``f(rows, z) = Φ z + γ`` for a state z of `size` floats.

    Output i is ((Φᵢ₀ z₀ + Φᵢ₁ z₁) + ...) + γᵢ.
    """
    rows = ', '.join(_names(f'p{row}_', size + 1) for row in range(size))
    outputs = [
        ' + '.join([*(f'p{row}_{col} * z{col}' for col in range(size)), f'p{row}_{size}'])
        for row in range(size)
    ]
    lines = [
        'def kernel(rows, z):',
        f'    {rows}, = rows',
        f'    {_names("z", size)}, = z',
        f'    return ({", ".join(outputs)},)',
    ]
    return _compile(lines)  # type: ignore[return-value]  # defined just above


@functools.cache
def readout_kernel(num_modes: int) -> ReadoutKernel:
    """Return ``f(shape, z) = ([q], [q̇], shape·q, shape·q̇)`` for z = [q, q̇] of 2N floats.

    Each dot product is (shape₀ q₀ + shape₁ q₁) + ..., left to right.
    """
    q = [f'z{index}' for index in range(num_modes)]
    qd = [f'z{index}' for index in range(num_modes, 2 * num_modes)]
    lines = [
        'def kernel(shape, z):',
        f'    {_names("s", num_modes)}, = shape',
        f'    {_names("z", 2 * num_modes)}, = z',
        f'    return ([{", ".join(q)}], [{", ".join(qd)}], '
        f'{" + ".join(f"s{i} * {v}" for i, v in enumerate(q))}, '
        f'{" + ".join(f"s{i} * {v}" for i, v in enumerate(qd))})',
    ]
    return _compile(lines)  # type: ignore[return-value]  # defined just above
