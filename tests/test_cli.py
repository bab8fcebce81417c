"""Tests of the command line as a user runs it: ``python -m snakelab`` in a subprocess.

Bad folders end in one line on stderr and a non-zero exit (no traceback), a closed pipe is
quiet, and SIGTERM / SIGINT leave no worker process behind.
"""

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from snakelab.__main__ import main


def _env():
    env = {k: v for k, v in os.environ.items() if k != "SNAKELAB_CACHE"}
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def snakelab(*args, cwd, stdout=subprocess.PIPE, timeout=120):
    """Run ``python -m snakelab *args`` to the end; returns the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "snakelab", *args], cwd=cwd, env=_env(), text=True,
                          stdin=subprocess.DEVNULL, stdout=stdout, stderr=subprocess.PIPE,
                          timeout=timeout)


def assert_one_clear_line(run, code, *phrases):
    assert run.returncode == code, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    for phrase in phrases:
        assert phrase in lines[0], lines[0]


# ---------------------------------------------------------------- folders (item 5)

@pytest.mark.parametrize("command", [["generate", "--frames", "3"], ["reproduce", "--quick"]])
def test_an_empty_cache_dir_is_refused_and_nothing_is_written(tmp_path, command):
    run = snakelab(*command, "--cache-dir", "", "--no-progress", cwd=tmp_path)
    assert run.returncode == 2
    assert "--cache-dir: must be a folder path, not an empty string" in run.stderr
    assert "Traceback" not in run.stderr
    assert not list(tmp_path.iterdir())  # the current directory stays empty


@pytest.mark.parametrize("command", [["generate", "--frames", "3"], ["export", "--frames", "3", "--out", "x"]])
def test_a_blank_cache_dir_is_refused_not_taken_as_a_folder_named_by_a_space(tmp_path, command):
    run = snakelab(*command, "--cache-dir", " ", "--no-progress", cwd=tmp_path)
    assert run.returncode == 2 and "Traceback" not in run.stderr  # argparse: its usage, then the error
    assert run.stderr.strip().splitlines()[-1].endswith(
        "argument --cache-dir: must be a folder path, not an empty string (which would mean the current directory)")
    assert not list(tmp_path.iterdir())


def test_an_empty_output_folder_is_refused(tmp_path):
    run = snakelab("reproduce", "--quick", "--out", "", "--no-progress", cwd=tmp_path)
    assert run.returncode == 2 and "--out: must be a folder path" in run.stderr
    assert not list(tmp_path.iterdir())


def test_the_library_refuses_an_empty_cache_dir_too(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:  # past argparse, e.g. main() called from Python
        main(["generate", "--frames", "3", "--cache-dir", " ", "--no-progress"])
    assert exc.value.code == 2
    assert "must be a folder path" in capsys.readouterr().err


def test_a_cache_dir_that_is_a_file_is_one_clear_line(tmp_path):
    (tmp_path / "cache").write_text("not a folder")
    run = snakelab("generate", "--frames", "3", "--jobs", "1", "--cache-dir", str(tmp_path / "cache"),
                   "--no-progress", cwd=tmp_path)
    assert_one_clear_line(run, 1, "snakelab generate: error:", "is a file, not a folder")
    run = snakelab("generate", "--frames", "3", "--jobs", "1", "--cache-dir", str(tmp_path / "cache" / "sub"),
                   "--no-progress", cwd=tmp_path)
    assert_one_clear_line(run, 1, "snakelab generate: error:", "Not a directory", "cache")


def test_a_folder_that_cannot_be_written_is_one_clear_line(tmp_path):
    # /sys refuses new folders even to root (a real permission error, wherever CI runs)
    run = snakelab("generate", "--frames", "3", "--jobs", "1", "--cache-dir", "/sys/snakelab-test-cache",
                   "--no-progress", cwd=tmp_path)
    assert_one_clear_line(run, 1, "snakelab generate: error:", "/sys/snakelab-test-cache")
    (tmp_path / "out").write_text("a file")
    run = snakelab("reproduce", "--quick", "--out", str(tmp_path / "out"), "--cache-dir", str(tmp_path / "c"),
                   "--no-progress", cwd=tmp_path)
    assert_one_clear_line(run, 1, "snakelab reproduce: error:", "out_dir", "is a file, not a folder")
    assert not (tmp_path / "c").exists()  # refused before any study ran


# ---------------------------------------------------------------- a closed pipe (item 5)

@pytest.mark.parametrize("args, code", [
    (["generate", "--frames", "3", "--jobs", "1", "--no-progress"], 128 + signal.SIGPIPE),
    (["--help"], 0),  # argparse itself ignores a failed write of the help text
])
def test_a_closed_pipe_is_quiet(tmp_path, args, code):
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader (``| head -1``) is gone before anything is written
    try:
        if "--frames" in args:
            args = [*args, "--cache-dir", str(tmp_path / "cache")]
        run = snakelab(*args, cwd=tmp_path, stdout=write_end)
    finally:
        os.close(write_end)
    assert run.returncode == code, run.stderr
    assert run.stderr == ""  # no BrokenPipeError traceback, no "Exception ignored"


# ---------------------------------------------------------------- signals (item 9)

def _workers(proc: psutil.Process) -> list[psutil.Process]:
    out = []
    for child in proc.children(recursive=True):
        try:
            if "popen_loky" in " ".join(child.cmdline()):
                out.append(child)
        except psutil.NoSuchProcess:
            pass
    return out


def _loky_tracker_note(line: str) -> bool:
    """A line of loky's resource-tracker warning (its message or the echoed ``warnings.warn`` call)."""
    return "loky/backend/resource_tracker.py" in line or line.strip().startswith("warnings.warn(")


@pytest.mark.parametrize("command, sig", [
    (["generate", "--frames", "2000", "--jobs", "2", "--chunk-size", "4"], signal.SIGTERM),
    (["generate", "--frames", "2000", "--jobs", "2", "--chunk-size", "4"], signal.SIGINT),
    (["reproduce", "--quick", "--jobs", "2"], signal.SIGTERM),
])
def test_a_killed_run_leaves_no_worker_process(tmp_path, command, sig):
    cmd = [sys.executable, "-m", "snakelab", *command, "--cache-dir", str(tmp_path / "cache"), "--no-progress"]
    if command[0] == "reproduce":
        cmd += ["--out", str(tmp_path / "results")]
    # as from a terminal: Ctrl-C's signal at its default disposition, whatever the test runner's process has
    # (a disposition of SIG_IGN is inherited, and Python then never raises KeyboardInterrupt)
    popen = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parent = psutil.Process(popen.pid)
    children = []
    try:
        deadline = time.monotonic() + 90
        while len(_workers(parent)) < 2 and time.monotonic() < deadline and popen.poll() is None:
            time.sleep(0.1)
        assert len(_workers(parent)) >= 2, "the run never started its workers"
        time.sleep(0.5)  # the workers are busy with chunks now
        children = parent.children(recursive=True)  # workers and joblib's resource trackers
        popen.send_signal(sig)
        stderr = popen.communicate(timeout=15)[1]
        _, alive = psutil.wait_procs(children, timeout=5)
        assert not alive, f"{len(alive)} child process(es) outlived the run"
        assert popen.returncode == 128 + sig
        kept = "finished chunks and studies" if command[0] == "reproduce" else "finished chunks"
        # snakelab's own output is that one line; loky's resource tracker (another process sharing
        # stderr) may add its shutdown note about a semaphore of a worker stopped mid-chunk
        ours = [line for line in stderr.strip().splitlines() if not _loky_tracker_note(line)]
        assert ours == [f"snakelab {command[0]}: interrupted by {signal.Signals(sig).name}; "
                        f"{kept} stay in the cache, a rerun resumes"], stderr
    finally:  # never leave a process of this test behind, whatever failed
        for child in children + (parent.children(recursive=True) if parent.is_running() else []):
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass
        if popen.poll() is None:
            popen.kill()
            popen.wait()


def test_stopping_workers_kills_one_that_ignores_sigterm_even_without_popen_kill(monkeypatch):
    """loky's worker processes have no ``Popen.kill``: the last resort is a signal by pid."""
    import multiprocessing

    from snakelab import __main__ as cli

    stubborn = subprocess.Popen([sys.executable, "-c", "import signal, time; "
                                 "signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(60)"])
    time.sleep(0.5)  # let it install its handler

    class LokyLike:  # what multiprocessing.active_children() gives for a loky worker
        pid = stubborn.pid

        def terminate(self):
            os.kill(self.pid, signal.SIGTERM)

        def join(self, timeout=None):
            try:
                stubborn.wait(timeout)
            except subprocess.TimeoutExpired:
                pass

        def is_alive(self):
            return stubborn.poll() is None

        def kill(self):
            raise AttributeError("'Popen' object has no attribute 'kill'")

    monkeypatch.setattr(multiprocessing, "active_children", lambda: [LokyLike()])
    try:
        cli._stop_workers(timeout=0.5)
        assert stubborn.wait(5) == -signal.SIGKILL
    finally:
        if stubborn.poll() is None:
            stubborn.kill()
