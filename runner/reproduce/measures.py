"""Swarm-wide measures of a run_case result (the worst over satellites or pairs)."""
def worst(result: dict, group: str, key: str, tol=None):
    """The largest measure over the satellites or pairs of a result (None = not settled wins)."""
    vals = []
    for m in result[group].values():
        vals.append(m["settling"][repr(float(tol))] if key == "settling" else m[key])
    if any(v is None for v in vals):
        return None
    return max(vals)


def swarm_settling(result: dict, tol):
    """Settling of the whole swarm: the latest over every |theta_ei| and every |theta_ij| (None = not settled)."""
    a, b = worst(result, "satellites", "settling", tol), worst(result, "pairs", "settling", tol)
    return None if a is None or b is None else max(a, b)


def swarm_floor(result: dict, group: str = "satellites") -> float:
    """The largest error floor (max over the last window) over the satellites or the pairs."""
    return max(m["floor_deg"] for m in result[group].values())
