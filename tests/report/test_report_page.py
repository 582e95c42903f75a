"""``blocks report``: the page holds every recorded sample exactly, loads nothing, escapes all.

The page's behaviour in a browser is tested in test_report_browser.py; here its content is read
back as text: the embedded arrays decode to the recorded bits, the page refers to no other file
or address, and text from the results folder cannot break out of where it is put.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from blocks import Diagram, Members, Simulator
from blocks.engine.results import Results, check_replaceable
from blocks.library import Constant, Gain
from blocks.report import REPORT_FILE, report_html, write_report
from tests.cli.test_cli import DIVERGING  # a run that fails at its 11th tick
from tests.report.pages import FIGURE1, check_policy, decode, page_data, run


@pytest.fixture(scope="module")
def figure1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("figure1") / "results"
    assert run("run", FIGURE1, "--out", out, "--duration", "2", "--engine", "python") == 0
    return out


def test_every_recorded_sample_is_on_the_page_bit_for_bit(figure1_run):
    results = Results.load(figure1_run)
    data = page_data(report_html(figure1_run))
    assert set(data["signals"]) == set(results.signals)
    for name, values in results.signals.items():
        signal = data["signals"][name]
        assert signal["stride"] == 1 and signal["rows"] == len(results.t)
        assert np.array_equal(decode(data["times"][signal["time"]]), results.times[name])
        for i, component in enumerate(signal["components"][0]):
            assert np.array_equal(decode(component), values[:, i])
    assert data["signals"]["arm.x"]["unit"] == "m"
    assert data["signals"]["arm.x"]["block"] == "arm" and data["signals"]["arm.x"]["port"] == "x"
    assert "stop" not in data


def test_the_page_loads_nothing_from_anywhere(figure1_run):
    html = report_html(figure1_run)
    csp = re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', html).group(1)
    assert "default-src 'none'" in csp
    check_policy(html)
    # The drawing and a button for every signal are there, and the run's plots are embedded.
    assert 'data-block="arm"' in html and 'data-source="arm.x"' in html
    buttons = html.count('<button type="button" data-signal=')
    assert buttons == len(Results.load(figure1_run).signals)
    assert html.count("<figure><img alt=") == len(list(figure1_run.glob("*.png")))
    assert "plotly.js v" in html
    # A diagram written flat is one drawing: its views are the top level alone.
    assert "<template" not in html.split("<script")[0]
    assert list(page_data(html)["views"]) == [""]


def test_the_policy_runs_only_the_pages_own_scripts_by_their_hashes(figure1_run):
    check_policy(report_html(figure1_run))


def test_the_report_is_written_into_the_folder_and_a_run_may_replace_it(figure1_run, tmp_path):
    path = write_report(figure1_run)
    assert path == figure1_run / REPORT_FILE and path.stat().st_size > 1_000_000
    check_replaceable(figure1_run)  # a later `blocks run --out` into it is not refused
    other = write_report(figure1_run, tmp_path / "elsewhere.html")
    assert other.read_bytes() == path.read_bytes()


def test_long_signals_keep_every_kth_row_and_say_so(figure1_run):
    data = page_data(report_html(figure1_run, max_points=300))
    signal = data["signals"]["arm.x"]
    assert signal["stride"] == 7 and signal["rows"] == 2001  # ceil(2001 / 300)
    t = decode(data["times"][signal["time"]])
    assert len(t) == 286 and np.array_equal(t, Results.load(figure1_run).t[::7])


def test_a_failed_run_is_marked_where_it_stopped(tmp_path):
    diagram = tmp_path / "diverging.yaml"
    diagram.write_text(DIVERGING)
    assert run("run", diagram, "--out", tmp_path / "out") == 1
    results = Results.load(tmp_path / "out")
    html = report_html(tmp_path / "out")
    data = page_data(html)
    assert data["stop"]["t"] == results.t[-1]
    assert data["stop"]["text"].startswith(f"run failed at t = {results.t[-1]:.6g} s")
    assert 'class="status status-failed"' in html and "not finite" in html
    # The failing tick's non-finite value travels as a float64 (JSON has no inf).
    values = decode(data["signals"]["acc.y"]["components"][0][0])
    assert not np.isfinite(values[-1]) and np.array_equal(values[:-1], results["acc.y"][:-1, 0])


def test_text_from_the_folder_cannot_leave_its_place(figure1_run, tmp_path):
    folder = tmp_path / "hostile"
    folder.mkdir()
    for name in ("results.npz", "diagram.yaml"):
        (folder / name).write_bytes((figure1_run / name).read_bytes())
    meta = json.loads((figure1_run / "metadata.json").read_text())
    attack = "</script><script>alert(1)</script><img src=x onerror=alert(2)>"
    meta |= {"diagram": attack, "error": attack, "status": "failed", "units": {"arm.x": attack}}
    meta["parameters"][attack] = attack
    (folder / "metadata.json").write_text(json.dumps(meta))
    html = report_html(folder)
    assert "alert(1)" in html  # it is shown ...
    assert "<script>alert" not in html and "<img src=x" not in html  # ... but as text
    assert html.count("<script") == 3  # the data, plotly.js, the page's script
    assert page_data(html)["signals"]["arm.x"]["unit"] == attack


def test_no_drawing_is_said_and_the_signals_stay(figure1_run, tmp_path):
    folder = tmp_path / "bare"
    folder.mkdir()
    for name in ("results.npz", "metadata.json"):
        (folder / name).write_bytes((figure1_run / name).read_bytes())
    html = report_html(folder)
    assert "No drawing: the results folder holds no copy of the diagram" in html
    assert "<svg" not in html.split('id="drawing"')[1].split("</div>")[0]
    assert len(page_data(html)["signals"]) == 14
    # A diagram that no longer loads (here: an FMU it names is gone) is said the same way.
    (folder / "diagram.yaml").write_text(
        "blocks:\n  plant: {type: fmu, path: gone.fmu}\nconnections: []\n"
    )
    assert "The diagram could not be drawn from" in report_html(folder)


def test_a_members_run_shows_each_member_up_to_a_cap(tmp_path):
    diagram = Diagram("members")
    diagram.add("c", Constant(1.0))
    diagram.add("g", Gain(Members(np.arange(25.0))))
    diagram.connect("c.y", "g.u")
    diagram.record("g.y")
    Simulator(diagram, base_step=0.1).run(1.0).save(tmp_path / "out")
    signal = page_data(report_html(tmp_path / "out"))["signals"]["g.y"]
    assert signal["members"] == 25 and signal["members_shown"] == 20
    assert [decode(m[0])[-1] for m in signal["components"]] == list(np.arange(20.0))


def test_command_line_mistakes_are_one_line_and_exit_2(tmp_path, capsys):
    assert run("report", tmp_path / "nowhere") == 2
    assert "no such folder" in capsys.readouterr().err
    assert run("report", tmp_path) == 2
    assert "holds no results.npz" in capsys.readouterr().err
    (tmp_path / "results.npz").write_bytes(b"not a zip")
    assert run("report", tmp_path) == 2
    err = capsys.readouterr().err
    assert "results.npz" in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_the_command_writes_the_page_and_extra_figures(figure1_run, tmp_path, capsys):
    figures = tmp_path / "analysis"
    assert run("analyze", FIGURE1, "impedance", "--out", figures) == 0
    capsys.readouterr()
    out = tmp_path / "page.html"
    assert run("report", figure1_run, "--out", out, "--figures", figures) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    html = out.read_text()
    for png in figures.glob("*.png"):
        assert f"<figcaption>{png.name}</figcaption>" in html
