"""`make browser-check`: a chapter run in JupyterLab in a real browser, one slider moved, screenshots before and after.

The explorers are checked the way a student meets them: JupyterLab starts headless on a free port
(as root with ``--allow-root``) on a temporary copy of the chapter (so autosave never touches the
committed notebook), Debian's Chromium (driven by Playwright for Python, with the system browser:
Playwright's own browser download is not used) opens it, runs all cells from the Run menu, waits for
the kernel to finish, takes a screenshot of the chapter's first explorer, drags the explorer's first
slider, waits until the explorer has redrawn its image and takes a second screenshot. It fails when
a cell errs, the explorer does not appear or the image does not change.

Not part of CI: it needs system packages. ``make browser-check`` installs them (``apt-get install -y
chromium``, ``pip install playwright``) and runs this script:

    .venv/bin/python .ci/browser_check.py [--chapter 04-descriptors] [--out results/browser-check]
"""

from __future__ import annotations

import argparse
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_lab(folder: Path, port: int, token: str, log) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--allow-root", f"--port={port}",
           "--ServerApp.ip=127.0.0.1", f"--ServerApp.token={token}", f"--ServerApp.root_dir={folder}",
           "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env.pop("MPLBACKEND", None)
    lab = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=folder)
    url = f"http://127.0.0.1:{port}/api/status?token={token}"
    for _ in range(120):
        try:
            with urllib.request.urlopen(url, timeout=2):
                return lab
        except OSError:
            if lab.poll() is not None:
                raise RuntimeError(f"jupyter lab exited with code {lab.returncode}") from None
            time.sleep(0.5)
    lab.terminate()
    raise RuntimeError("jupyter lab did not answer within a minute")


def run_chapter(page, url: str, timeout_s: float) -> None:
    page.goto(url)
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=120_000)
    page.wait_for_function("() => document.body.innerText.includes('Idle')", timeout=120_000)  # the kernel is up
    page.locator(".lm-MenuBar-itemLabel", has_text="Run").first.click()
    page.locator(".lm-Menu .lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$")).click()
    page.wait_for_timeout(2000)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:  # no cell waits, every prompt has a number, the kernel is idle
        # textContent, not innerText: JupyterLab hides off-screen cells (content-visibility), whose innerText is empty
        state = page.evaluate("""() => {
            const prompts = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')].map(p => p.textContent);
            return {busy: prompts.filter(t => t.includes('*')).length,
                    unnumbered: prompts.filter(t => !/[0-9]/.test(t)).length,
                    idle: document.querySelector('#jp-main-statusbar').textContent.includes('Idle'),
                    tracebacks: [...document.querySelectorAll('.jp-RenderedText')].filter(
                        e => e.textContent.includes('Traceback (most recent call last)')).length};
        }""")
        if state["tracebacks"]:
            raise RuntimeError("a cell raised an exception (see the screenshot)")
        if state["busy"] == 0 and state["unnumbered"] == 0 and state["idle"]:
            return
        page.wait_for_timeout(1000)
    raise RuntimeError(f"the chapter did not finish within {timeout_s:.0f} s")


def check(chapter: str, out: Path, timeout_s: float) -> tuple[Path, Path]:
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="snakelab-browser-") as tmp:
        folder = Path(tmp)
        shutil.copy(ROOT / "notebooks" / f"{chapter}.ipynb", folder / f"{chapter}.ipynb")
        port, token = free_port(), secrets.token_hex(16)
        with open(out / "jupyterlab.log", "w") as log:
            lab = start_lab(folder, port, token, log)
            try:
                with sync_playwright() as pw:
                    browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
                    page = browser.new_page(viewport={"width": 1400, "height": 1000})
                    try:
                        run_chapter(page, f"http://127.0.0.1:{port}/lab/tree/{chapter}.ipynb?token={token}", timeout_s)
                        explorer = page.locator(".jp-OutputArea-output .widget-vbox:has(img.widget-image)").first
                        explorer.scroll_into_view_if_needed()
                        image = explorer.locator("img.widget-image").first
                        image.wait_for(state="visible", timeout=60_000)
                        page.wait_for_timeout(500)
                        before = out / f"{chapter}-before.png"
                        explorer.screenshot(path=str(before))
                        src = image.get_attribute("src")
                        handle = explorer.locator(".noUi-handle").first
                        box = handle.bounding_box()
                        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
                        page.mouse.down()
                        page.mouse.move(box["x"] + box["width"] / 2 + 70, box["y"] + box["height"] / 2, steps=10)
                        page.mouse.up()
                        page.wait_for_function("([img, old]) => img.getAttribute('src') !== old", arg=[
                            image.element_handle(), src], timeout=60_000)
                        page.wait_for_timeout(500)
                        after = out / f"{chapter}-after.png"
                        explorer.screenshot(path=str(after))
                    except Exception:
                        page.screenshot(path=str(out / f"{chapter}-failure.png"), full_page=True)
                        raise
                    finally:
                        browser.close()
            finally:
                lab.terminate()
                try:
                    lab.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    lab.kill()
    return before, after


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--chapter", default="04-descriptors", help="notebook name without .ipynb")
    p.add_argument("--out", default=str(ROOT / "results" / "browser-check"), help="folder of the screenshots")
    p.add_argument("--timeout", type=float, default=900.0, help="seconds the chapter may take to run")
    args = p.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is missing: apt-get install -y chromium (make browser-check does)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    before, after = check(args.chapter, Path(args.out), args.timeout)
    print(f"{args.chapter}: ran in JupyterLab + Chromium, moved one slider, the explorer redrew "
          f"({time.perf_counter() - t0:.0f} s)\n  before: {before}\n  after:  {after}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
