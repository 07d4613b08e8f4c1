"""The flight report (daemon/report.py, `teleopd report`): the summary numbers on a synthetic
flight written by the real FlightLog, a multi-part and a torn log, the page's self-containment,
and the page opened in a headless Chromium (skipped, with the reason, where none is
installed; `.ci/run` installs Debian's chromium)."""

from __future__ import annotations

import re
import shutil
import subprocess
import uuid
from pathlib import Path

import numpy as np
import pytest

from daemon.cli import main
from daemon.report import flight_parts, load_flight, summarize, write_report
from intent.metrics import steering_entropy
from tests.support.synthetic_flight import RATE_HZ, write_synthetic_flight

SECONDS = 120.0
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    directory = tmp_path_factory.mktemp("flight")
    return write_synthetic_flight(directory, SECONDS)


def test_summary_numbers_of_a_synthetic_flight(flight):
    [path] = flight["paths"]
    data = load_flight(path)
    summary = summarize(data)
    assert summary.ticks == flight["ticks"] == int(SECONDS * RATE_HZ)
    assert summary.duration_s == pytest.approx(SECONDS)
    assert summary.parts == 1
    assert summary.deadline_misses == flight["misses"] > 0
    assert summary.worker_restarts == 1
    assert summary.watchdog_trips == 0 and summary.tick_errors == 0
    assert summary.time_in_state_s.keys() == flight["time_in_state_s"].keys()
    for state, seconds in flight["time_in_state_s"].items():
        assert summary.time_in_state_s[state] == pytest.approx(seconds, abs=1e-6), state
    assert summary.time_in_state_s["OFFBOARD_RAW"] == pytest.approx(0.1 * SECONDS, abs=1e-6)
    rounded = [(round(t, 6), e) for t, e in summary.events]
    assert rounded == [(round(t, 6), e) for t, e in flight["events"]]
    # one engaged segment (20 % .. 90 %: ASSIST and RAW are both engaged)
    [segment] = summary.segments
    assert segment.start_s == pytest.approx(0.2 * SECONDS)
    assert segment.end_s == pytest.approx(0.9 * SECONDS - 1 / RATE_HZ)
    engaged = [s.startswith("OFFBOARD") for s in data.state]
    stick = data.col("stick_yaw")[engaged]
    assert segment.jse_stick == pytest.approx(steering_entropy(stick, 1 / RATE_HZ))
    # the command is the smoothed stick: lower entropy on the pilot's error scale
    assert segment.jse_command < segment.jse_stick
    expected_assisted = np.mean([a == 1 for a in data.col("assisted")[engaged]])
    assert segment.assisted_fraction == pytest.approx(expected_assisted)


def test_a_log_in_several_parts_reads_as_one_flight(tmp_path):
    flight = write_synthetic_flight(tmp_path, 60.0, max_file_mb=0.03)
    assert len(flight["paths"]) >= 3
    for part in flight["paths"]:  # any part names the whole flight
        assert flight_parts(part) == flight["paths"]
    summary = summarize(load_flight(flight["paths"][1]))
    assert summary.parts == len(flight["paths"])
    assert summary.ticks == flight["ticks"]
    ticks = load_flight(flight["paths"][0]).col("tick")
    assert np.array_equal(ticks, np.arange(flight["ticks"]))


def test_a_torn_log_reports_up_to_its_last_whole_block(tmp_path):
    flight = write_synthetic_flight(tmp_path, 30.0)
    [path] = flight["paths"]
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 700])  # a power cut in the middle of the last block
    out = tmp_path / "torn.html"
    summary = write_report(path, out)
    assert 0 < summary.ticks < flight["ticks"]
    assert summary.ticks % 50 == 0  # whole blocks of flush_every_ticks rows
    assert out.stat().st_size > 10_000


def test_cli_writes_a_self_contained_page_and_fails_cleanly(flight, tmp_path, capsys):
    out = tmp_path / "report.html"
    assert main(["report", str(flight["paths"][0]), "-o", str(out)]) == 0
    page = out.read_text()
    assert page.count("<img ") == 3 and page.count('src="data:image/png;base64,') == 3
    assert not re.search(r"(?:src|href)=\"(?!data:)", page)  # nothing to fetch
    assert "http://" not in page and "https://" not in page and "<script" not in page
    assert "OFFBOARD_RAW" in page and "JSE" in page
    assert "teleopd report:" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "missing.csv.gz")]) == 1
    empty = tmp_path / "flight-x-001.csv.gz"
    empty.write_bytes(b"")
    assert main(["report", str(empty)]) == 1
    assert "no rows" in capsys.readouterr().err


def _chromium(url: str, user_data_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    """Headless Chromium as root on a CI box: no sandbox, no GPU, nothing in the background,
    a fresh profile; any network use fails (the page must need none)."""
    return subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={user_data_dir}",
            "--proxy-server=127.0.0.1:9",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=10000",
            *extra,
            url,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _console(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


# what the checker copy of the page logs once it has loaded: images decoded / images
_CHECKER = """<script nonce="{nonce}">
document.addEventListener("securitypolicyviolation",
  e => console.error("CSP " + e.violatedDirective));
window.addEventListener("load", () => {{
  const imgs = Array.from(document.images);
  const ok = imgs.filter(i => i.complete && i.naturalWidth > 0).length;
  console.log("REPORT-FIGURES " + ok + "/" + imgs.length);
}});
</script>"""


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium on this machine (Debian: apt-get install chromium; .ci/run installs it)",
)
def test_the_page_opens_in_headless_chromium_with_its_figures_and_no_console_errors(
    flight, tmp_path
):
    out = tmp_path / "report.html"
    write_report(flight["paths"][0], out)
    # the page as written: it loads, logs nothing (no error, no blocked fetch), has its figures
    plain = _chromium(out.as_uri(), tmp_path / "profile-1", "--dump-dom")
    assert plain.returncode == 0, plain.stderr[-2000:]
    assert _console(plain.stderr) == [], _console(plain.stderr)
    assert plain.stdout.count("data:image/png;base64,") == 3
    assert "Time in each state" in plain.stdout
    # a copy with a checker script (its nonce added to the page's own policy): every figure
    # decodes and nothing breaks the policy
    nonce = uuid.uuid4().hex
    page = out.read_text()
    page = page.replace("default-src 'none';", f"default-src 'none'; script-src 'nonce-{nonce}';")
    page = page.replace("</body>", _CHECKER.format(nonce=nonce) + "</body>")
    checked = tmp_path / "checked.html"
    checked.write_text(page)
    run = _chromium(checked.as_uri(), tmp_path / "profile-2", "--dump-dom")
    messages = _console(run.stderr)
    assert len(messages) == 1 and '"REPORT-FIGURES 3/3"' in messages[0], messages
