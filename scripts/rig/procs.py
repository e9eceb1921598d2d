"""Launching and stopping the rig's programs (tether-plant, tether-fw, tether-gw, ...).

A Launcher starts each program in its own session (so its process group is its own and a
signal to the group reaches whatever it started), with its output in log files, and stops
every program it started on every exit path: Launcher is a context manager, and its stop()
sends SIGCONT (a frozen process must be able to handle the stop signal), then the stop signal
(SIGINT by default: the programs flush their CSVs and write their summaries), waits, and ends
what is still running with SIGKILL.

A program that was replaced by another process (a restart by scripts/fault-node.sh writes
the new pid into the program's pid file) is followed through its pid file: pid() and stop()
use the newest pid found there.
"""
import os
import signal
import subprocess
import time

STDOUT = subprocess.STDOUT


def pid_alive(pid):
    """True while a process with this pid runs (a zombie, exited but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rpartition(")")[2].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def read_pid_file(path):
    """The pid written in path, or None when the file is missing or holds no number."""
    try:
        with open(path) as f:
            return int(f.read().strip())
    except (OSError, ValueError):
        return None


def terminate_on_sigterm():
    """SIGTERM raises KeyboardInterrupt in the main thread, so that the with-blocks of the
    launchers stop their programs as on Ctrl-C."""
    def on_term(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, on_term)


class Launcher:
    """The programs of one run, by name.

    env: the environment of every program (None: this process's)."""

    def __init__(self, env=None):
        self.env = env
        self.procs = {}       # name -> subprocess.Popen
        self.pid_files = {}   # name -> path of its pid file
        self._files = []

    # ---- starting -------------------------------------------------------------------------
    def start(self, name, cmd, stdout=None, stderr=None, pid_file=None, new_session=True):
        """Starts cmd (a list) as program `name` and returns its Popen.

        stdout, stderr: a path (truncated), None (/dev/null), or for stderr STDOUT (into the
        stdout file). pid_file: a path where its pid is written (and read back by pid())."""
        if name in self.procs and self.procs[name].poll() is None:
            raise ValueError(f"a program named {name} is running already")
        out = self._open(stdout)
        err = STDOUT if stderr is STDOUT else self._open(stderr)
        p = subprocess.Popen(cmd, stdout=out, stderr=err, env=self.env, stdin=subprocess.DEVNULL,
                             start_new_session=new_session)
        self.procs[name] = p
        if pid_file is not None:
            with open(pid_file, "w") as f:
                f.write(str(p.pid))
            self.pid_files[name] = pid_file
        return p

    def _open(self, path):
        if path is None:
            return subprocess.DEVNULL
        f = open(path, "w")
        self._files.append(f)
        return f

    # ---- looking --------------------------------------------------------------------------
    def pid(self, name):
        """The newest pid of program `name`: from its pid file when it has one."""
        if name in self.pid_files:
            pid = read_pid_file(self.pid_files[name])
            if pid is not None:
                return pid
        p = self.procs.get(name)
        return p.pid if p is not None else None

    def replaced(self, name):
        """True when the pid file names another process than the one started here."""
        p = self.procs.get(name)
        return p is not None and self.pid(name) != p.pid

    def alive(self, name):
        """True while the newest process of `name` runs (our child: not yet exited)."""
        p = self.procs.get(name)
        pid = self.pid(name)
        if pid is None:
            return False
        if p is not None and pid == p.pid:
            return p.poll() is None
        return pid_alive(pid)

    def returncode(self, name):
        """Exit status of the process started as `name` (None while it runs)."""
        p = self.procs.get(name)
        return p.poll() if p is not None else None

    def wait(self, name, timeout_s):
        """Waits up to timeout_s for the process started as `name`; its exit status or None."""
        try:
            return self.procs[name].wait(max(0.0, timeout_s))
        except subprocess.TimeoutExpired:
            return None

    # ---- stopping -------------------------------------------------------------------------
    def _signal(self, pid, sig, group):
        """sig to the process group led by pid (group) or, failing that, to pid alone: once."""
        if group:
            try:
                os.killpg(pid, sig)
                return
            except OSError:
                pass
        try:
            os.kill(pid, sig)
        except OSError:
            pass

    def send(self, name, sig):
        """Sends sig to the newest process of `name` (and its group, when started here)."""
        pid = self.pid(name)
        if pid is not None:
            self._signal(pid, sig, group=self._is_leader(name, pid))

    def _is_leader(self, name, pid):
        p = self.procs.get(name)
        return p is not None and p.pid == pid

    def stop(self, names=None, sig=signal.SIGINT, timeout_s=10.0):
        """Stops programs (default: all, in the order started): SIGCONT then sig to each, then
        waits up to timeout_s in all; what still runs then gets SIGKILL. Returns the names of
        the programs started here that needed SIGKILL."""
        names = list(self.procs) if names is None else list(names)
        targets = []   # (name, pid, popen or None)
        for name in names:
            p = self.procs.get(name)
            pids = []
            if p is not None and p.poll() is None:
                pids.append(p.pid)
            newest = self.pid(name)
            if newest is not None and (p is None or newest != p.pid):
                pids.append(newest)
            for pid in pids:
                targets.append((name, pid, p if p is not None and p.pid == pid else None))
        for _, pid, p in targets:
            self._signal(pid, signal.SIGCONT, group=p is not None)
            self._signal(pid, sig, group=p is not None)
        deadline = time.monotonic() + timeout_s
        killed = []
        for name, pid, p in targets:
            if p is not None:
                try:
                    p.wait(max(0.1, deadline - time.monotonic()))
                    continue
                except subprocess.TimeoutExpired:
                    pass
                self._signal(pid, signal.SIGKILL, group=True)
                p.wait()
                killed.append(name)
            else:
                while pid_alive(pid) and time.monotonic() < deadline:
                    time.sleep(0.05)
                if pid_alive(pid):
                    self._signal(pid, signal.SIGKILL, group=False)
        return killed

    def close(self, timeout_s=5.0):
        """Stops whatever still runs and closes the log files."""
        try:
            self.stop(timeout_s=timeout_s)
        finally:
            for f in self._files:
                f.close()
            self._files = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
