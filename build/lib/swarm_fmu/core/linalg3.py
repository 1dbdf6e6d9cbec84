"""3-vector and 3x3-matrix helpers on tuples (rows), for the few places that are not hot."""
import math

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def matvec(m, v) -> Vec3:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def transpose(m) -> Mat3:
    return tuple(tuple(m[j][i] for j in range(3)) for i in range(3))


def matmul(a, b) -> Mat3:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def as_mat3(m) -> Mat3:
    """Any 3x3 nested sequence as a tuple of float rows."""
    rows = tuple(tuple(float(x) for x in row) for row in m)
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        raise ValueError("expected a 3x3 matrix")
    return rows


def as_vec3(v) -> Vec3:
    out = tuple(float(x) for x in v)
    if len(out) != 3:
        raise ValueError("expected a 3-vector")
    return out


def det(m) -> float:
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def inverse(m) -> Mat3:
    d = det(m)
    if d == 0.0:
        raise ValueError("singular matrix")
    a, b, c = m[0]
    e, f, g = m[1]
    h, i, j = m[2]
    return (((f * j - g * i) / d, (c * i - b * j) / d, (b * g - c * f) / d),
            ((g * h - e * j) / d, (a * j - c * h) / d, (c * e - a * g) / d),
            ((e * i - f * h) / d, (b * h - a * i) / d, (a * f - b * e) / d))


def sym_eigvals(m) -> Vec3:
    """Eigenvalues of a symmetric 3x3 matrix, ascending (closed-form trigonometric method)."""
    p1 = m[0][1] ** 2 + m[0][2] ** 2 + m[1][2] ** 2
    q = (m[0][0] + m[1][1] + m[2][2]) / 3.0
    if p1 == 0.0:
        return tuple(sorted((m[0][0], m[1][1], m[2][2])))
    p2 = (m[0][0] - q) ** 2 + (m[1][1] - q) ** 2 + (m[2][2] - q) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    bm = tuple(tuple((m[i][j] - (q if i == j else 0.0)) / p for j in range(3)) for i in range(3))
    r = max(-1.0, min(1.0, det(bm) / 2.0))
    phi = math.acos(r) / 3.0
    e1 = q + 2.0 * p * math.cos(phi)
    e3 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    e2 = 3.0 * q - e1 - e3
    return tuple(sorted((e1, e2, e3)))
