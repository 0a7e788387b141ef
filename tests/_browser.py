"""Headless Chromium for the page tests (Debian's ``chromium-headless-shell``; skip without)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np


def _chromium() -> str | None:
    env = os.environ.get("MCTTOOL_CHROMIUM")   # a binary to use, or "none" to skip
    if env:
        return env if os.access(env, os.X_OK) else None
    for name in ("chromium-headless-shell", "chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    for path in ("/usr/lib/chromium/chromium-headless-shell", "/usr/lib/chromium/headless_shell",
                 "/usr/lib/chromium/chromium"):
        if os.access(path, os.X_OK):
            return path
    return None


def _screenshot(browser, page: Path, png: Path, budget_ms: int, tmp: Path) -> list[str]:
    """Render ``page`` offline; return the page's console lines."""
    flags = [
        "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run", f"--user-data-dir={tmp / 'profile'}",
        "--host-resolver-rules=MAP * ~NOTFOUND",   # no network: the page must not need it
        "--enable-logging=stderr", "--v=0", f"--screenshot={png}", "--window-size=800,600",
        f"--virtual-time-budget={budget_ms}",
    ]
    proc = subprocess.run([browser, *flags, page.as_uri()], capture_output=True, text=True,
                          timeout=90)
    assert png.exists(), f"no screenshot; chromium said:\n{proc.stderr[-2000:]}"
    return [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]


def _rgb(png: Path) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(png)[30:, :, :3]   # below meshcat's "Open Controls" bar
