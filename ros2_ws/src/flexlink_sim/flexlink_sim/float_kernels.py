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

#: f(rows, z) -> W z + c, for the rows [Wᵢ cᵢ] one after the other (`transition.Transition`).
AffineKernel = Callable[[Sequence[float], Sequence[float]], tuple[float, ...]]
#: f(coeffs, t) -> (Σ_k c_ek T_k(t) for each entry e), for t in [-1, 1].
ChebyshevKernel = Callable[[Sequence[float], float], tuple[float, ...]]
#: f(shape, z) -> (q, q̇, shape·q, shape·q̇) for z = [q, q̇].
ReadoutKernel = Callable[
    [Sequence[float], Sequence[float]], tuple[list[float], list[float], float, float]
]


def _compile(lines: list[str], name: str) -> object:
    """Return the function `kernel` that `lines` define (generated from sizes only).

    It is named ``flexlink_sim.float_kernels.<name>``, which the module's ``__getattr__``
    resolves to the same function, so that pickle can send a model that holds one to another
    process (by reference, as it does any module-level function).
    """
    namespace: dict[str, object] = {}
    exec('\n'.join(lines) + '\n', namespace)  # the source holds no outside input
    kernel = namespace['kernel']
    kernel.__name__ = kernel.__qualname__ = name  # type: ignore[attr-defined]
    kernel.__module__ = __name__
    return kernel


def __getattr__(name: str) -> object:
    """Resolve the names of generated kernels.

    ``affine_<outputs>_<inputs>``, ``readout_<N>``, ``chebyshev_<degree of each entry>``.
    """
    kind, _, sizes = name.partition('_')
    numbers = sizes.split('_')
    if all(n.isdigit() for n in numbers):
        if kind == 'affine' and len(numbers) == 2:
            return affine_kernel(int(numbers[0]), int(numbers[1]))
        if kind == 'readout' and len(numbers) == 1:
            return readout_kernel(int(numbers[0]))
        if kind == 'chebyshev':
            return chebyshev_kernel(tuple(int(n) for n in numbers))
    msg = f'module {__name__!r} has no attribute {name!r}'
    raise AttributeError(msg)


def _names(prefix: str, count: int) -> str:
    return ', '.join(f'{prefix}{index}' for index in range(count))


@functools.cache
def affine_kernel(outputs: int, inputs: int) -> AffineKernel:
    """Return ``f(rows, z) = W z + c`` for z of `inputs` floats and `outputs` results.

    `rows` holds each output's (Wᵢ₀, ..., Wᵢ,ₙ₋₁, cᵢ) one after the other; output i is
    ((Wᵢ₀ z₀ + Wᵢ₁ z₁) + ...) + cᵢ. A step's map Φ z + γ is the square case.
    """
    weights = ', '.join(_names(f'w{row}_', inputs + 1) for row in range(outputs))
    sums = [
        ' + '.join([*(f'w{row}_{col} * z{col}' for col in range(inputs)), f'w{row}_{inputs}'])
        for row in range(outputs)
    ]
    lines = [
        'def kernel(rows, z):',
        f'    {weights}, = rows',
        f'    {_names("z", inputs)}, = z',
        f'    return ({", ".join(sums)},)',
    ]
    return _compile(lines, f'affine_{outputs}_{inputs}')  # type: ignore[return-value]


@functools.cache
def chebyshev_kernel(degrees: tuple[int, ...]) -> ChebyshevKernel:
    """Return ``f(coeffs, t) = (Σ_{k <= d_e} c_ek T_k(t) for each entry e)``, d_e = `degrees`[e].

    `coeffs` holds each entry's (c_e1, ..., c_e,d_e, c_e0) one after the other. T_1 = t and
    T_(k+1) = (2t) T_k - T_(k-1), computed once for all entries; entry e is
    ((c_e1 T_1 + c_e2 T_2) + ...) + c_e0, so an entry of degree 0 costs nothing.
    """
    top = max(degrees, default=0)
    lines = ['def kernel(coeffs, t):']
    names = ', '.join(f'c{entry}_{k}' for entry, degree in enumerate(degrees)
                      for k in (*range(1, degree + 1), 0))
    lines.append(f'    {names}, = coeffs')
    lines.append('    t1 = t')
    if top >= 2:
        lines.append('    two_t = 2.0 * t')
        lines.append('    t2 = two_t * t - 1.0')
    lines += [f'    t{k} = two_t * t{k - 1} - t{k - 2}' for k in range(3, top + 1)]
    sums = [' + '.join([*(f'c{entry}_{k} * t{k}' for k in range(1, degree + 1)), f'c{entry}_0'])
            for entry, degree in enumerate(degrees)]
    lines.append(f'    return ({", ".join(sums)},)')
    return _compile(lines, 'chebyshev_' + '_'.join(map(str, degrees)))  # type: ignore[return-value]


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
    return _compile(lines, f'readout_{num_modes}')  # type: ignore[return-value]
