"""rig.procs.Launcher: every program it starts is stopped on every exit path."""
import os
import signal
import time

import pytest

from rig.procs import STDOUT, Launcher, pid_alive


def wait_gone(pid, timeout_s=5.0):
    end = time.monotonic() + timeout_s
    while pid_alive(pid) and time.monotonic() < end:
        time.sleep(0.02)
    return not pid_alive(pid)


def test_stop_ends_programs_and_their_children(tmp_path):
    with Launcher() as L:
        L.start("parent", ["bash", "-c", f"sleep 30 & echo $! >{tmp_path}/child; wait"],
                stdout=str(tmp_path / "p.log"), stderr=STDOUT)
        for _ in range(250):
            if (tmp_path / "child").exists() and (tmp_path / "child").read_text().strip():
                break
            time.sleep(0.02)
        child = int((tmp_path / "child").read_text())
        assert L.alive("parent") and pid_alive(child)
        # SIGTERM: a background job of a non-interactive shell ignores SIGINT
        assert L.stop(sig=signal.SIGTERM, timeout_s=5) == []
        assert not L.alive("parent")
        assert wait_gone(child), "the program's own child outlived the stop (process group not signalled)"


def test_leaving_the_with_block_by_an_exception_stops_everything():
    with pytest.raises(RuntimeError):
        with Launcher() as L:
            p = L.start("sleeper", ["sleep", "30"])
            raise RuntimeError("a campaign bug")
    assert p.poll() is not None


def test_a_program_that_ignores_the_stop_signal_gets_sigkill():
    with Launcher() as L:
        L.start("stubborn", ["bash", "-c", "trap '' INT TERM; while :; do sleep 0.05; done"])
        time.sleep(0.3)
        assert L.stop(sig=signal.SIGINT, timeout_s=0.5) == ["stubborn"]
        assert L.returncode("stubborn") == -signal.SIGKILL


def test_a_frozen_program_is_continued_so_that_it_can_stop():
    with Launcher() as L:
        p = L.start("frozen", ["sleep", "30"])
        os.kill(p.pid, signal.SIGSTOP)
        assert L.stop(sig=signal.SIGTERM, timeout_s=5) == []
        assert p.returncode == -signal.SIGTERM


def test_a_replaced_program_is_followed_through_its_pid_file(tmp_path):
    pid_file = str(tmp_path / "fw.pid")
    with Launcher() as L:
        first = L.start("fw", ["sleep", "30"], pid_file=pid_file)
        assert int(open(pid_file).read()) == first.pid and not L.replaced("fw")
        first.kill()
        first.wait()
        import subprocess
        second = subprocess.Popen(["sleep", "30"])   # a restart by someone else (fault-node.sh)
        with open(pid_file, "w") as f:
            f.write(str(second.pid))
        assert L.replaced("fw") and L.pid("fw") == second.pid and L.alive("fw")
        L.stop(timeout_s=5)
        assert second.wait(5) == -signal.SIGINT


def test_output_goes_to_the_named_files(tmp_path):
    with Launcher() as L:
        L.start("echo", ["bash", "-c", "echo out; echo err >&2"], stdout=str(tmp_path / "o"), stderr=str(tmp_path / "e"))
        assert L.wait("echo", 10) == 0
    assert (tmp_path / "o").read_text() == "out\n" and (tmp_path / "e").read_text() == "err\n"


def test_starting_a_running_name_twice_is_refused():
    with Launcher() as L:
        L.start("a", ["sleep", "30"])
        with pytest.raises(ValueError):
            L.start("a", ["sleep", "30"])
