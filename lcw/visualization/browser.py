"""Headless Chromium: a screenshot of a page (the MeshCat replay), robust to Chromium's virtual-time hangs."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """Path of a Chromium/Chrome executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    html_path: Path,
    png_path: Path,
    *,
    virtual_time_ms: int = 2000,
    window_size: tuple[int, int] = (1024, 768),
    chromium: str | None = None,
    timeout_s: float = 60.0,
    attempts: int = 3,
) -> Path:
    """Open ``html_path`` in headless Chromium and save a screenshot after ``virtual_time_ms`` of page time.

    Headless Chromium's virtual-time mode sometimes never finishes its budget and hangs without writing the
    image: measured here (Chromium 156, Debian 12) in 1 of 23 runs of the replay page, which otherwise take
    2-5 s. With ``--run-all-compositor-stages-before-draw`` (used here) no run of 109 hung, 1-8 s each.
    Each attempt still gets ``timeout_s`` seconds of wall time; a hung one is killed with its
    whole process group (renderer, GPU and zygote processes) and retried with a fresh profile, up to
    ``attempts`` times.

    Raises FileNotFoundError if no Chromium is installed, ValueError on a bad argument, RuntimeError if
    every attempt fails or hangs, or Chromium writes no image.
    """
    if attempts < 1:
        raise ValueError(f"attempts must be >= 1, got {attempts}")
    if not timeout_s > 0.0:
        raise ValueError(f"timeout_s must be > 0 s, got {timeout_s} s")
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError(f"no Chromium found on PATH (looked for {', '.join(CHROMIUM_NAMES)})")
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    if not html_path.is_file():
        raise FileNotFoundError(f"no replay to open at {html_path}")
    failures: list[str] = []
    for attempt in range(1, attempts + 1):
        png_path.unlink(missing_ok=True)
        with tempfile.TemporaryDirectory(prefix="lcw-chromium-") as profile:
            cmd = [
                exe,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-unsafe-swiftshader",
                "--use-angle=swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--hide-scrollbars",
                "--run-all-compositor-stages-before-draw",
                f"--user-data-dir={profile}",
                f"--screenshot={png_path}",
                f"--window-size={window_size[0]},{window_size[1]}",
                f"--virtual-time-budget={int(virtual_time_ms)}",
                html_path.as_uri(),
            ]
            returncode, stderr = _run_process_group(cmd, timeout_s)
        if returncode == 0 and png_path.is_file():
            return png_path
        if returncode is None:
            failures.append(f"attempt {attempt}: hung, killed after {timeout_s:g} s")
        else:
            failures.append(f"attempt {attempt}: exit {returncode}, image written: {png_path.is_file()}")
    raise RuntimeError(
        f"Chromium failed to screenshot {html_path} in {attempts} attempt(s) "
        f"({'; '.join(failures)}); its last output:\n{stderr[-2000:]}"
    )


def _run_process_group(cmd: Sequence[str], timeout_s: float) -> tuple[int | None, str]:
    """Run ``cmd`` in a new session; return (exit code, stderr), or (None, stderr) if it had to be killed.

    On timeout the whole process group gets SIGKILL, so no helper process outlives the call.
    """
    proc = subprocess.Popen(
        list(cmd),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        errors="replace",
        start_new_session=True,
    )
    try:
        _, err = proc.communicate(timeout=timeout_s)
        return proc.returncode, err or ""
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        try:
            _, err = proc.communicate(timeout=10.0)
        except subprocess.TimeoutExpired:  # a child left the group and holds the pipe
            proc.kill()
            err = ""
        return None, err or ""
