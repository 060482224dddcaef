"""The example script runs and draws its figure."""
import os
import subprocess
import sys


def test_compare_example_writes_its_figure(tmp_path):
    here = os.path.dirname(os.path.abspath(__file__))
    script = os.path.join(here, "..", "..", "python", "examples", "compare.py")
    png = tmp_path / "compare.png"
    r = subprocess.run([sys.executable, script, "--out", str(png)], capture_output=True,
                       text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stderr
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
    # It reports the numbers it plotted: J and the time-delay margin of each controller.
    assert "mrac" in r.stdout and "l1" in r.stdout and "J" in r.stdout
