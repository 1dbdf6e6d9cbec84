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


def band(results: dict, key: str, tol):
    """Swarm settling of `key` and of its ensemble members (group "band", meta base = key).

    Returns (the base value, [every member's value incl. the base], {member: value}); None = not
    settled. The members are the truncation-level changes of cases.ENSEMBLE."""
    base = swarm_settling(results[key], tol)
    members = {"base": base}
    for k, r in results.items():
        if r.get("group") == "band" and r["meta"].get("base") == key:
            members[r["param"]] = swarm_settling(r, tol) if r["status"] == "ok" else None
    return base, list(members.values()), members


def band_text(values, robust_s: float) -> tuple[str, str]:
    """(the band as 'min–max s' or 'never settles', the robustness verdict) of one ensemble."""
    done = [v for v in values if v is not None]
    if not done:
        return "not settled in any member", "robust (never settles)"
    lo, hi = min(done), max(done)
    rng = f"{lo:.2f}–{hi:.2f}" if hi > lo else f"{lo:.2f}"
    if len(done) < len(values):
        return f"{rng}; {len(values) - len(done)} of {len(values)} not settled", "not robust (settles or not)"
    width = hi - lo
    if width <= robust_s + 1e-9:
        return rng, f"robust to {max(width, 0.01):.2f} s"
    return rng, f"±{width / 2:.2f} s" if width < 2 else f"±{width / 2:.1f} s"
