"""gcs_tools.sweep.when2fail: thresholds along a weakening and a growing axis, first failure ends."""

from gcs_tools.sweep.when2fail import GROW_KEY, WEAK_KEY, figure, markdown, thresholds


def rows_for(ok):
    """ok(weak, grow) -> success, on a 1.0..0.3 x 0..0.05 grid, one scenario, two controllers."""
    weak = [1.0 - 0.1 * k for k in range(8)]
    grow = [0.0, 0.01, 0.02]
    return [
        {"scenario": "s", "controller": c, WEAK_KEY: w, GROW_KEY: g, "success": ok(c, w, g)}
        for c in ("a", "b")
        for w in weak
        for g in grow
    ]


def test_first_failure_ends_the_ramp(tmp_path):
    def ok(c, w, g):
        if c == "a":
            return w > 0.45 - 10 * g and not (abs(w - 0.9) < 1e-9 and g == 0.0) or (w == 1.0 and g == 0.0)
        return g < 0.015 and w > 0.75

    th = thresholds(rows_for(ok))
    # a: at g = 0 it fails at 0.9 already (a later success at 0.8 does not count)
    assert th[("s", "a")]["weak"] == 1.0
    assert th[("s", "a")]["boundary"][0.01] == 0.4 or abs(th[("s", "a")]["boundary"][0.01] - 0.4) < 1e-9
    assert th[("s", "a")]["grow"] == 0.02
    assert abs(th[("s", "b")]["weak"] - 0.8) < 1e-9 and th[("s", "b")]["grow"] == 0.01
    assert th[("s", "b")]["boundary"][0.02] is None
    text = markdown(th)
    assert "| a | 1 | >= 2 cm (end of the grid) |" in text and "| b | 0.8 | 1 cm |" in text
    assert figure(th, tmp_path / "w.png").stat().st_size > 1000
