"""How the grader's child is started, as isolated as this machine allows (:func:`probe`;
docs/grading.md, "How graded code runs"):

* ``root`` (Gradescope): ``unshare`` starts :func:`main` as PID 1 of new PID, mount, network and IPC
  namespaces; it builds a root of read-only binds on a size-limited tmpfs with the grader and the
  reference covered, chroots there and starts the child as the sandbox user (``setpriv``, no
  capabilities, ``env -i``, no keyrings: :mod:`labkit.sandbox.keys`). PID 1's exit kills the rest.
* ``userns``: the same in a user namespace, as the user.
* ``plain``: its own session, limits and clean environment; :func:`main` is a subreaper that kills
  every descendant before it exits. Nothing is hidden.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field

from labkit.sandbox import keys

MODES = ("root", "userns", "plain")
#: the user the child runs as under root: the autograder's setup.sh creates the first
SANDBOX_USERS = ("labkit-sandbox", "nobody")
#: system folders every child's root has (read-only); links among them (a merged /usr) are kept as links
SYSTEM = ("/usr", "/bin", "/sbin", "/lib", "/lib64", "/lib32", "/libx32", "/etc")
#: the device nodes a Python process needs
DEVICES = ("null", "zero", "full", "random", "urandom")

#: -I -S ignores every PYTHON* variable, the user site and .pth files; the import paths come in argv[1]
CHILD_BOOT = (
    "import sys, json\n"
    "cfg = json.loads(sys.argv[1])\n"
    "sys.path[:] = [p for p in sys.path if p] + cfg['path']\n"
    "import importlib.util, importlib.abc, os\n"
    "class _Labkit(importlib.abc.MetaPathFinder):\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        d = cfg['packages'].get(name)\n"
    "        if d is None:\n"
    "            return None\n"
    "        return importlib.util.spec_from_file_location(name, os.path.join(d, '__init__.py'),\n"
    "                                                      submodule_search_locations=[d])\n"
    "sys.meta_path.insert(0, _Labkit())\n"
    "from labkit.sandbox.child import serve\n"
    "serve()\n")

#: the launcher: stdlib only, with labkit's parent folder (argv[1]) on the path
LAUNCH_BOOT = ("import sys\nsys.path.insert(0, sys.argv[1])\n"
               "from labkit.sandbox.launch import main\nmain(sys.argv[2])\n")


@dataclass
class Limits:
    """Resource limits of the child (and of everything it starts)."""

    memory: int = 2 * 2**30  # RLIMIT_AS, bytes: the child's own imports take about a fifth
    cpu: int = 600  # RLIMIT_CPU, seconds of CPU per process (the parent's wall-clock limits come first)
    file_size: int = 16 * 2**20  # RLIMIT_FSIZE, bytes: no file the child writes grows beyond this
    processes: int = 64  # processes and threads it may add (RLIMIT_NPROC above what its user runs)
    open_files: int = 256  # RLIMIT_NOFILE
    workdir_size: int = 64 * 2**20  # the tmpfs of its working folder (root / userns)


@dataclass
class Plan:
    """Everything needed to start one child; the parent runs ``argv()``."""

    mode: str
    python: str  # the interpreter the launcher runs with (the parent's)
    child_python: str  # the child's interpreter, as the child sees it
    labkit_root: str  # the folder holding the labkit package, for the launcher
    child_path: list  # the child's sys.path besides the standard library (as the child sees it)
    child_packages: dict  # labkit and its data package labkit.urdf -> their folders, as the child sees them
    stage: str  # an empty folder of the parent's: the child's tmpfs (root, userns) or its cwd (plain)
    uid: int = -1
    gid: int = -1
    reads: list = field(default_factory=list)  # folders bind-mounted read-only into the child's root
    hide: list = field(default_factory=list)  # folders / files inside them the child must not see
    limits: Limits = field(default_factory=Limits)
    unshare: str = ""
    setpriv: str = ""
    env: dict = field(default_factory=dict)
    base_tasks: int = 0  # processes the child's user runs already (RLIMIT_NPROC counts them)
    net: bool = False  # network and IPC namespaces of its own (root / userns, where unshare --net --ipc works)

    def argv(self) -> list:
        cfg = json.dumps({**asdict(self), "limits": asdict(self.limits)})
        launcher = [self.python, "-I", "-S", "-B", "-c", LAUNCH_BOOT, self.labkit_root, cfg]
        if self.mode == "plain":
            return launcher
        ns = [self.unshare, "--pid", "--fork", "--mount-proc", "--mount"] + (["--net", "--ipc"] if self.net else []) + [
            "--propagation", "private", "--kill-child=SIGKILL"]
        if self.mode == "userns":
            ns[1:1] = ["--user", "--map-root-user"]
        return ns + launcher

    def describe(self) -> str:
        """What isolates the child here, for the report."""
        net = ("no network" if self.net else
               "but it shares this machine's network (unshare --net --ipc is not allowed here)")
        if self.mode == "root":
            return (f"child isolated: runs as uid {self.uid} in its own PID and mount namespace and a root of its "
                    f"own (the system, Python and labkit read-only, the reference and the grader absent, a "
                    f"{self.limits.workdir_size >> 20} MB working folder), memory {self.limits.memory >> 20} MB, "
                    f"CPU {self.limits.cpu} s, a clean environment, {net}, {keys.describe()}")
        if self.mode == "userns":
            return (f"child isolated in its own user, PID and mount namespace and a root of its own (reference and "
                    f"grader absent, read-only but its working folder; {net}; {keys.describe()}), but it shares "
                    f"your user: labkit does not run as root, so it cannot give the child a user of its own")
        return ("child NOT isolated from your files: no namespaces on this machine, so it runs as your user and can "
                f"read and change what you can (limits, a clean environment, its own session and {keys.describe()} "
                "still apply); grade untrusted code as root (e.g. the Gradescope autograder)")


# -- the parent side: what this machine allows ------------------------------------------------------
def _which(name: str) -> str:
    return shutil.which(name, path="/usr/bin:/bin:/usr/sbin:/sbin") or shutil.which(name) or ""


@functools.cache
def _probed() -> tuple:
    """(the strongest mode, whether unshare --net --ipc works in it), once a process."""
    unshare, setpriv = _which("unshare"), _which("setpriv")
    if not (sys.platform.startswith("linux") and unshare and setpriv):
        return "plain", False
    args = [unshare, "--pid", "--fork", "--mount-proc", "--mount", "--propagation", "private", "true"]
    if os.geteuid() == 0 and _ok(args) and sandbox_user() is not None:
        user = []
    elif _ok([unshare, "--user", "--map-root-user"] + args[1:]):
        user = ["--user", "--map-root-user"]
    else:
        return "plain", False
    return "userns" if user else "root", _ok([unshare] + user + ["--net", "--ipc"] + args[1:])


def probe() -> str:
    return _probed()[0]


def network_isolated() -> bool:
    return _probed()[1]


def _ok(argv) -> bool:
    try:
        return subprocess.run(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              timeout=20).returncode == 0
    except (OSError, subprocess.SubprocessError):
        return False


def sandbox_user():
    """(uid, gid) of the user the child runs as under root, or None."""
    import pwd

    for name in SANDBOX_USERS:
        with contextlib.suppress(KeyError):
            pw = pwd.getpwnam(name)
            return pw.pw_uid, pw.pw_gid
    return None


def child_sys_path() -> list:
    """The site folders and those .pth files added (a path with site-packages / dist-packages in
    it): not the cwd, a test runner's additions or labkit's checkout (labkit comes through the
    child's own finder, without solutions beside it)."""
    import site

    out = [p for p in site.getsitepackages() if os.path.isdir(p)]
    for p in sys.path:
        parts = p.split(os.sep) if p else []
        if p and p not in out and os.path.isdir(p) and ("site-packages" in parts or "dist-packages" in parts):
            out.append(p)
    return out


def plan(stage: str, mode: str | None = None, hide=(), limits: Limits | None = None) -> Plan:
    """The plan for one child in the empty folder ``stage``; ``hide``: what it must not see (not in plain mode)."""
    mode = mode or probe()
    if mode not in MODES:
        raise ValueError(f"isolation mode {mode!r}: one of {', '.join(MODES)}")
    import labkit

    labkit_dir = os.path.dirname(os.path.realpath(labkit.__file__))
    real_python = os.path.realpath(sys.executable)
    prefix = os.path.realpath(sys.base_prefix)
    path = child_sys_path()
    from labkit.model.data import URDF_DIR

    packages = {"labkit": labkit_dir, "labkit.urdf": os.path.realpath(URDF_DIR)}
    p = Plan(mode=mode, python=sys.executable, child_python=real_python, labkit_root=os.path.dirname(labkit_dir),
             child_path=list(path), child_packages=dict(packages), stage=stage, limits=limits or Limits(),
             unshare=_which("unshare"), setpriv=_which("setpriv"))
    p.env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8", "MPLBACKEND": "Agg",
             "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if mode == "plain":
        return p
    p.net = network_isolated()
    p.hide = sorted({os.path.realpath(h) for h in hide if os.path.exists(h)})
    p.reads = _outermost([prefix] + [os.path.realpath(x) for x in [*path, *packages.values()]])
    if mode == "root":
        user = sandbox_user()
        if user is None:
            raise RuntimeError("no user to run graded code as (create labkit-sandbox, or nobody must exist)")
        p.uid, p.gid = user
        p.base_tasks = _user_tasks(p.uid)
        if not real_python.startswith(prefix + os.sep):
            raise RuntimeError(f"the interpreter {real_python} is not inside its prefix {prefix}")
    return p


def _outermost(paths) -> list:
    """The paths not inside another one (or a system folder, bound anyway)."""
    out = []
    for q in sorted(set(paths), key=len):
        if any(q == o or q.startswith(o.rstrip(os.sep) + os.sep) for o in out + list(SYSTEM)):
            continue
        out.append(q)
    return sorted(out)


# -- the launcher: runs as PID 1 of the namespace (or as a subreaper), never runs student code ------
MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC, MS_REMOUNT, MS_BIND, MS_REC = 1, 2, 4, 8, 32, 4096, 16384
PR_SET_PDEATHSIG, PR_SET_DUMPABLE, PR_SET_CHILD_SUBREAPER = 1, 4, 36


def _mount(src, target, fstype, flags, data=None):
    def c(text):
        return text.encode() if text else None

    if keys._lib().mount(c(src), c(target), c(fstype), ctypes.c_ulong(flags), c(data)) != 0:
        e = ctypes.get_errno()
        raise OSError(e, f"mount {target}: {os.strerror(e)}")


def prctl(option, arg):
    keys._lib().prctl(option, ctypes.c_ulong(arg), 0, 0, 0)


def _log(msg: str) -> None:
    with contextlib.suppress(OSError):
        os.write(2, f"labkit sandbox: {msg}\n".encode())


def _bind_ro(src: str, dst: str) -> None:
    _makedirs(dst)
    _mount(src, dst, None, MS_BIND | MS_REC)
    _mount("", dst, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_NODEV)


def _makedirs(path: str) -> None:
    os.makedirs(path, mode=0o755, exist_ok=True)


def _isolate(cfg: dict) -> str:
    """The child's root (root / userns modes): returns the working folder, as seen after chroot."""
    stage = cfg["stage"]
    lim = cfg["limits"]
    _mount("labkit-sandbox", stage, "tmpfs", MS_NOSUID | MS_NODEV, f"size={lim['workdir_size']},mode=0755")
    new = os.path.join(stage, "root")
    os.mkdir(new, 0o755)
    for d in SYSTEM:
        if os.path.islink(d):
            os.symlink(os.readlink(d), new + d)
        elif os.path.isdir(d):
            _bind_ro(d, new + d)
    for d in cfg["reads"]:
        if os.path.isdir(d) and not os.path.exists(new + d):
            _bind_ro(d, new + d)
    _makedirs(new + "/dev")
    for dev in DEVICES:
        if os.path.exists(f"/dev/{dev}"):
            open(f"{new}/dev/{dev}", "w").close()
            _mount(f"/dev/{dev}", f"{new}/dev/{dev}", None, MS_BIND)
    _makedirs(new + "/proc")
    _mount("proc", new + "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    _makedirs(new + "/tmp")  # may exist already: a folder the child reads may lie under /tmp
    os.chmod(new + "/tmp", 0o1777)
    _makedirs(new + "/sandbox")
    os.mkdir(new + "/sandbox/work", 0o700)
    if cfg["mode"] == "root":
        os.chown(new + "/sandbox/work", cfg["uid"], cfg["gid"])
    # inside what is bound: the grader and the reference, covered by empty read-only mounts
    for h in cfg["hide"]:
        t = new + h
        if not os.path.lexists(t):
            continue
        try:
            if os.path.isdir(t):
                _mount("labkit-hidden", t, "tmpfs", MS_NOSUID | MS_NODEV | MS_RDONLY, "size=4k,mode=0555")
            else:
                _mount("/dev/null", t, None, MS_BIND)
        except OSError as e:
            _log(f"cannot hide {h}: {e}")
            raise SystemExit(70)
    os.chroot(new)
    os.chdir("/")
    return "/sandbox/work"


def _set_limits(lim: dict, base_tasks: int) -> None:
    R = resource
    for which, value in ((R.RLIMIT_AS, lim["memory"]), (R.RLIMIT_CPU, lim["cpu"]), (R.RLIMIT_FSIZE, lim["file_size"]),
                         (R.RLIMIT_NOFILE, lim["open_files"]), (R.RLIMIT_CORE, 0),
                         (R.RLIMIT_NPROC, base_tasks + int(lim["processes"]))):
        with contextlib.suppress(ValueError, OSError):
            R.setrlimit(which, (int(value), int(value)))


def _user_tasks(uid: int) -> int:
    """Processes and threads the user runs now (RLIMIT_NPROC counts them all)."""
    n = 0
    for d in filter(str.isdigit, os.listdir("/proc")):
        with contextlib.suppress(OSError):
            if os.stat(f"/proc/{d}").st_uid == uid:
                n += len(os.listdir(f"/proc/{d}/task"))
    return n


def proc_stat(pid) -> list:
    """The fields of /proc/PID/stat after the command's name (state, ppid, ...); [] once it is gone."""
    with contextlib.suppress(OSError, IndexError), open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()
    return []


def parents() -> dict:
    """pid -> parent pid of every process this one sees (a scan of /proc)."""
    return {int(d): int(st[1]) for d in filter(str.isdigit, os.listdir("/proc"))
            if len(st := proc_stat(d)) > 1 and st[1].isdigit()}


def _descendants(root: int) -> list:
    parent = parents()
    out, frontier = [], {root}
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier]
        out.extend(kids)
        frontier = set(kids)
    return out


def _kill_all() -> None:
    """Plain mode: kill every descendant (orphans were re-parented to this subreaper) and reap them."""
    t_end = time.monotonic() + 10
    while True:
        pids = _descendants(os.getpid()) if time.monotonic() < t_end else []
        for p in pids:
            with contextlib.suppress(OSError):
                os.kill(p, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):
            while os.waitpid(-1, os.WNOHANG)[0]:
                pass
        if not pids:
            return
        time.sleep(0.01)


def _exec_child(cfg: dict, work: str) -> None:
    """In the forked process: limits, then the child interpreter as the sandbox user."""
    os.chdir(work)
    if cfg["mode"] == "plain":
        os.setsid()
    # root: the parent counted the sandbox user's processes; userns: a fresh namespace counts from
    # zero; plain: the user's own processes, counted here
    base = cfg["base_tasks"] if cfg["mode"] == "root" else _user_tasks(os.getuid()) if cfg["mode"] == "plain" else 0
    _set_limits(cfg["limits"], base)
    # the OOM killer's first pick (RLIMIT_AS bounds each process, not their sum), never the grader
    with contextlib.suppress(OSError):
        with open("/proc/self/oom_score_adj", "w") as f:
            f.write("1000")
    # the session keyring came from the grader: a new, empty one, then no keyrings at all (its
    # uid's user keyrings would outlive it, for the next grading to read)
    keys.fresh_session()
    if not keys.refuse():
        _log("no seccomp filter here: the child has a session keyring of its own, but shares its uid's user keyrings")
    env = dict(cfg["env"], HOME=work, TMPDIR="/tmp" if cfg["mode"] != "plain" else work)
    child = [cfg["child_python"], "-I", "-S", "-B", "-c", CHILD_BOOT,
             json.dumps({"path": cfg["child_path"], "packages": cfg["child_packages"]})]
    # no capabilities, no new privileges; root: the sandbox user without groups; userns: no way back to root
    own = {"root": [f"--reuid={cfg['uid']}", f"--regid={cfg['gid']}", "--clear-groups"],
           "userns": ["--securebits=+noroot,+noroot_locked,+no_setuid_fixup,+no_setuid_fixup_locked"]}.get(cfg["mode"])
    drop = [cfg["setpriv"], *own, "--no-new-privs", "--inh-caps=-all", "--bounding-set=-all", "--"] if own else []
    argv = drop + ["/usr/bin/env", "-i"] + [f"{k}={v}" for k, v in env.items()] + child
    os.execv(argv[0], argv)


def main(cfg_text: str) -> None:
    """The launcher (the module docstring); exits with the child's exit status."""
    cfg = json.loads(cfg_text)
    for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):  # each stops the child (plain: every descendant)
        signal.signal(s, signal.default_int_handler)  # raises KeyboardInterrupt
    code = 0
    try:
        if cfg["mode"] == "plain":
            prctl(PR_SET_CHILD_SUBREAPER, 1)
            prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
            work = cfg["stage"]
        else:
            work = _isolate(cfg)
        pid = os.fork()
        if pid == 0:
            for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
                signal.signal(s, signal.SIG_DFL)
            try:
                _exec_child(cfg, work)
            except BaseException as e:  # noqa: BLE001
                _log(f"cannot start the child: {e}")
            os._exit(71)
        while True:
            done, status = os.waitpid(-1, 0)
            if done == pid:
                code = os.waitstatus_to_exitcode(status)
                code = 128 - code if code < 0 else code
                break
    except (KeyboardInterrupt, ChildProcessError):
        code = 143
    finally:
        for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
        if cfg["mode"] == "plain":
            _kill_all()
    # root / userns: this is PID 1; its exit kills every process left in the namespace
    os._exit(code)
