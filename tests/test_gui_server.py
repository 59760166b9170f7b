"""The page's loop without a browser: its events applied between steps, refusals shown, Apply, Record and Save."""

import socket

import pytest

pytest.importorskip("viser", reason="the gui extra is missing: pip install 'wmppi[gui]'")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from wmppi.gui.server import GuiApp

    app = GuiApp("push_box", device="cpu", port=_free_port(), samples=16, traces=4,
                 out=tmp_path_factory.mktemp("gui"))
    yield app
    app.close()


def _events(app, *events):
    for e in events:
        app.events.put(e)
    app.handle_events()


def test_live_changes_refusals_and_pending_rebuild_values(app):
    assert app.server.get_host() == "127.0.0.1"
    _events(app, ("set", "objective.0.weight", 0.7, 0.0))
    assert app.planner.objective.weights()[0] == pytest.approx(0.7) and app.doc.task.objective[0].weight == 0.7
    assert "the planner reads 0.7" in app.message_box.content
    app.handles["robots.0.controls.1.noise_sigma"].value = -2.0
    _events(app, ("set", "robots.0.controls.1.noise_sigma", -2.0, 0.0))
    assert "Refused" in app.message_box.content and "noise_sigma" in app.message_box.content
    assert app.handles["robots.0.controls.1.noise_sigma"].value == 0.4  # back to the value in use
    assert app.planner.mppi.sigma.numpy()[1] == pytest.approx(0.4)
    _events(app, ("set", "objective.0.weight", float("nan"), 0.0))
    assert "Refused" in app.message_box.content and app.planner.objective.weights()[0] == pytest.approx(0.7)
    _events(app, ("set", "mppi.samples", 24, 0.0))
    assert app.pending == {"mppi.samples": 24} and app.planner.config.samples == 16
    _events(app, ("apply",))
    assert app.planner.config.samples == 24 and app.pending == {}
    assert app.planner.objective.weights()[0] == pytest.approx(0.7)  # the live value kept in the new planner


def test_steps_record_and_save(app, tmp_path):
    from wmppi.recorder import load_traces
    from wmppi.task import load_task

    app.record_path.value = str(tmp_path / "run.viser")
    _events(app, ("record",))
    assert app.record_button.label == "Stop recording"
    _events(app, ("step",))
    app.serve(max_steps=app.steps + 1)
    app.running = True
    app.serve(max_steps=app.steps + 3)
    app.running = False
    _events(app, ("record",))
    assert (tmp_path / "run.viser").is_file() and len(load_traces(tmp_path / "run.viser")["time"]) == 4
    app.save_path.value = str(tmp_path / "tuned.yaml")
    _events(app, ("save",))
    assert load_task(tmp_path / "tuned.yaml").objective[0].weight == pytest.approx(0.7)
    _events(app, ("pose", "2"))
    assert app.pose == "2" and app.steps == 0


def test_the_page_is_drawn_at_most_draw_rate_times_a_second(app, monkeypatch):
    draws, clock = [], [0.0]
    monkeypatch.setattr(app.recorder, "record", lambda *a, **k: draws.append(clock[0]))
    monkeypatch.setattr("wmppi.gui.server.time.perf_counter", lambda: clock[0])
    monkeypatch.setattr("wmppi.gui.server.DRAW_RATE", 4.0)
    app.running, app._last_draw, app._draw_time = True, -1.0, 0.0
    for _ in range(100):  # 1 s of draw requests, one every 10 ms
        app._draw()
        clock[0] += 0.01
    app.running = False
    assert len(draws) == 4 and all(b - a >= 0.25 - 1e-9 for a, b in zip(draws, draws[1:]))


def test_a_first_ctrl_c_stops_the_loop_after_its_step_and_a_second_interrupts_at_once(app):
    from wmppi.gui.command import _stop_at_the_next_step

    handler = _stop_at_the_next_step(app)
    app.running = True
    app.serve(max_steps=app.steps + 1)  # planning runs while no stop is asked
    steps = app.steps
    assert steps >= 1
    try:
        handler(2, None)  # Ctrl-C (SIGINT)
        assert app.stop_requested
        app.serve(max_steps=app.steps + 3)
        assert app.steps == steps  # stopped before another step
        with pytest.raises(KeyboardInterrupt):
            handler(2, None)  # a second Ctrl-C does not wait for the loop
    finally:
        app.running = app.stop_requested = False
