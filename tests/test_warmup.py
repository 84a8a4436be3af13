"""The warm-up covers every registered navigator and follower, and reports a failing task."""

from ftnav import warmup
from ftnav.control.follower import follower_names
from ftnav.control.registry import navigator_names


def test_every_navigator_and_follower_has_a_warmup_task():
    names = set(warmup.tasks())
    for nav in navigator_names():
        assert any(n.startswith(f"{nav}/") for n in names), nav
    for fol in follower_names():
        assert any(n.startswith("planned/") and n.endswith(f"/{fol}") for n in names), fol


def test_a_failing_task_is_reported_not_raised(monkeypatch):
    def boom():
        raise RuntimeError("kernel broke\nsecond line")

    monkeypatch.setattr(warmup, "tasks", lambda: {"boom": boom})
    name, _, err = warmup._one("boom")
    assert name == "boom" and err == "RuntimeError: kernel broke"
    assert warmup.main(["--jobs", "1"]) == 0
    assert warmup.main(["--jobs", "1", "--strict"]) == 1
