"""Physical validity of an inertia tensor: symmetric, positive definite, triangle inequality."""
from .linalg3 import sym_eigvals


def inertia_problems(J, rtol: float = 1e-12) -> list[str]:
    """Human-readable reasons why J (3x3, kg m^2) is not a rigid body's inertia; [] if it is."""
    problems = []
    try:
        rows = [[float(x) for x in row] for row in J]
        if len(rows) != 3 or any(len(r) != 3 for r in rows):
            return ["must be a 3x3 matrix"]
    except (TypeError, ValueError):
        return ["must be a 3x3 matrix of numbers"]
    scale = max(abs(x) for r in rows for x in r) or 1.0
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if abs(rows[i][j] - rows[j][i]) > rtol * scale:
            problems.append(f"not symmetric: J[{i + 1}][{j + 1}] = {rows[i][j]} but "
                            f"J[{j + 1}][{i + 1}] = {rows[j][i]}")
    if problems:
        return problems
    lam = sym_eigvals(rows)
    if lam[0] <= 0.0:
        return [f"not positive definite: principal moments {lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g}"]
    if lam[2] > lam[0] + lam[1] * (1.0 + rtol):
        problems.append(f"principal moments {lam[0]:.6g}, {lam[1]:.6g}, {lam[2]:.6g} violate the "
                        f"triangle inequality ({lam[2]:.6g} > {lam[0]:.6g} + {lam[1]:.6g})")
    return problems
