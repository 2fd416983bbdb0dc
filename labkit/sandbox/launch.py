"""How the grader's child is started: in its own PID and mount namespace, as an unprivileged
user, with the reference solutions and the grader hidden, limits on memory, CPU, file size and
processes, a clean environment and a working folder of its own.

Three isolation levels, the strongest this machine allows (:func:`probe`):

* ``root`` (labkit runs as root, as on Gradescope): ``unshare --pid --fork --mount-proc -m``
  starts :func:`main` as PID 1 of a new PID namespace; it hides the given folders under empty
  tmpfs mounts, makes every other mount read-only, mounts a size-limited tmpfs as the child's
  working folder, and starts the child as the sandbox user (``setpriv --reuid --regid
  --clear-groups --no-new-privs``, all capabilities dropped) with ``env -i``. A folder the child
  needs but that user cannot read (a Python under a 0700 home) is bind-mounted read-only to a
  place it can. When PID 1 exits, the kernel kills every process left in the namespace: a double
  fork cannot escape, and once ``unshare`` has reaped PID 1 no descendant is alive.
* ``userns`` (an ordinary user whose kernel allows user namespaces): the same inside a user
  namespace, but the child keeps the user's uid (with no capabilities): it shares its user.
* ``plain`` (neither): the child gets its own session, the limits and the clean environment;
  :func:`main` is a child subreaper that kills every descendant before it exits. Nothing is
  hidden from the child, which shares the user.

The parent (:mod:`labkit.grading.runner`) builds a :class:`Plan` with :func:`plan`, runs
:meth:`Plan.argv` with pipes for stdin / stdout / stderr (inherited by the child) and stops it
with :meth:`Plan.stop`.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field

MODES = ("root", "userns", "plain")
#: the user the child runs as when labkit runs as root: a user made for it if there is one
#: (the autograder's setup.sh creates it), else nobody
SANDBOX_USERS = ("labkit-sandbox", "nobody")
#: folders anyone may write on a usual Linux: made read-only for the child
WORLD_WRITABLE = ("/tmp", "/var/tmp", "/dev/shm", "/run/lock", "/dev/mqueue")

#: the child's interpreter starts here: -I -S ignores every PYTHON* variable, the user site and
#: .pth files; the paths it may import from come in argv[1]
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
    """Everything needed to start one child; ``argv()`` is what the parent runs."""

    mode: str
    python: str  # the interpreter the launcher runs with (the parent's)
    child_python: str  # the child's interpreter, as the child sees it
    labkit_root: str  # the folder holding the labkit package, for the launcher
    child_path: list  # the child's sys.path besides the standard library (as the child sees it)
    child_packages: dict  # labkit and its data package labkit.urdf -> their folders, as the child sees them
    stage: str  # an empty folder of the parent's: the child's tmpfs (root, userns) or its cwd (plain)
    uid: int = -1
    gid: int = -1
    hide: list = field(default_factory=list)  # folders / files the child must not see
    binds: list = field(default_factory=list)  # [source, index]: mounted read-only at stage/ro/index
    limits: Limits = field(default_factory=Limits)
    unshare: str = ""
    setpriv: str = ""
    env: dict = field(default_factory=dict)
    base_tasks: int = 0  # processes the child's user runs already (RLIMIT_NPROC counts them)

    def argv(self) -> list:
        cfg = json.dumps({**asdict(self), "limits": asdict(self.limits)})
        launcher = [self.python, "-I", "-S", "-B", "-c", LAUNCH_BOOT, self.labkit_root, cfg]
        if self.mode == "plain":
            return launcher
        ns = [self.unshare, "--pid", "--fork", "--mount-proc", "--mount", "--propagation", "private",
              "--kill-child=SIGKILL"]
        if self.mode == "userns":
            ns[1:1] = ["--user", "--map-root-user"]
        return ns + launcher

    def describe(self) -> str:
        """One line for the report: what isolates the child here."""
        if self.mode == "root":
            return (f"child isolated: runs as uid {self.uid} in its own PID and mount namespace, reference and "
                    f"grader hidden, file system read-only but its {self.limits.workdir_size >> 20} MB working "
                    f"folder, memory {self.limits.memory >> 20} MB, CPU {self.limits.cpu} s, clean environment")
        if self.mode == "userns":
            return ("child isolated in its own user, PID and mount namespace (reference and grader hidden, file "
                    "system read-only but its working folder), but it shares your user: labkit does not run as "
                    "root, so it cannot give the child a user of its own")
        return ("child NOT isolated from your files: no namespaces on this machine, so it runs as your user and can "
                "read and change what you can (limits, a clean environment and its own session still apply); "
                "grade untrusted code as root (e.g. the Gradescope autograder)")


# -- the parent side: what this machine allows ------------------------------------------------------
_PROBED: dict = {}


def _which(name: str) -> str:
    for d in ("/usr/bin", "/bin", "/usr/sbin", "/sbin"):
        p = os.path.join(d, name)
        if os.access(p, os.X_OK):
            return p
    return shutil.which(name) or ""


def probe() -> str:
    """The strongest isolation mode available to this process (cached)."""
    if "mode" in _PROBED:
        return _PROBED["mode"]
    mode = "plain"
    unshare, setpriv = _which("unshare"), _which("setpriv")
    if sys.platform.startswith("linux") and unshare and setpriv:
        args = [unshare, "--pid", "--fork", "--mount-proc", "--mount", "--propagation", "private", "true"]
        if os.geteuid() == 0 and _ok(args) and sandbox_user() is not None:
            mode = "root"
        elif _ok([unshare, "--user", "--map-root-user"] + args[1:]):
            mode = "userns"
    _PROBED["mode"] = mode
    return mode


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
        try:
            pw = pwd.getpwnam(name)
        except KeyError:
            continue
        return pw.pw_uid, pw.pw_gid
    return None


def can_read(path: str, uid: int, gid: int) -> bool:
    """Can ``uid`` (primary group ``gid``, no others) reach and read ``path``? (Every folder on the
    way needs x, the path itself r, and x if it is a folder.)"""
    path = os.path.realpath(path)

    def allowed(st, bit_u, bit_g, bit_o):
        if st.st_uid == uid:
            return bool(st.st_mode & bit_u)
        if st.st_gid == gid:
            return bool(st.st_mode & bit_g)
        return bool(st.st_mode & bit_o)

    parts = path.split(os.sep)
    cur = os.sep
    for p in parts[1:-1]:
        cur = os.path.join(cur, p)
        try:
            st = os.stat(cur)
        except OSError:
            return False
        if not allowed(st, 0o100, 0o010, 0o001):
            return False
    try:
        st = os.stat(path)
    except OSError:
        return False
    if not allowed(st, 0o400, 0o040, 0o004):
        return False
    import stat

    return not stat.S_ISDIR(st.st_mode) or allowed(st, 0o100, 0o010, 0o001)


def child_sys_path() -> list:
    """The folders the child imports third-party packages from: this interpreter's site folders
    and the package folders .pth files added (any path with a site-packages / dist-packages
    folder in it); not the current folder, not a test runner's additions, not labkit's source
    checkout (the child finds labkit through its own finder, without solutions beside it)."""
    import site

    out = [p for p in site.getsitepackages() if os.path.isdir(p)]
    for p in sys.path:
        parts = p.split(os.sep) if p else []
        if p and p not in out and os.path.isdir(p) and ("site-packages" in parts or "dist-packages" in parts):
            out.append(p)
    return out


def plan(stage: str, mode: str | None = None, hide=(), limits: Limits | None = None) -> Plan:
    """The plan for one child: ``stage`` an empty folder of the parent's; ``hide`` the folders and
    files the child must not see (ignored in plain mode, which cannot hide anything)."""
    mode = mode or probe()
    if mode not in MODES:
        raise ValueError(f"isolation mode {mode!r}: one of {', '.join(MODES)}")
    import labkit

    labkit_dir = os.path.dirname(os.path.realpath(labkit.__file__))
    labkit_root = os.path.dirname(labkit_dir)
    real_python = os.path.realpath(sys.executable)
    prefix = os.path.realpath(sys.base_prefix)
    path = child_sys_path()
    from labkit.model.data import URDF_DIR

    packages = {"labkit": labkit_dir, "labkit.urdf": os.path.realpath(URDF_DIR)}
    p = Plan(mode=mode, python=sys.executable, child_python=real_python, labkit_root=labkit_root,
             child_path=list(path), child_packages=dict(packages), stage=stage, limits=limits or Limits(),
             unshare=_which("unshare"), setpriv=_which("setpriv"))
    p.env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8", "MPLBACKEND": "Agg",
             "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    if mode == "plain":
        return p
    p.hide = sorted({os.path.realpath(h) for h in hide if os.path.exists(h)})
    if mode == "root":
        user = sandbox_user()
        if user is None:
            raise RuntimeError("no user to run graded code as (create labkit-sandbox, or nobody must exist)")
        p.uid, p.gid = user
        p.base_tasks = _user_tasks(p.uid)
        # what the sandbox user cannot read is bind-mounted read-only under stage/ro/<i>
        maps = []

        def reach(src: str) -> str:
            for s, d in maps:
                if src == s or src.startswith(s + os.sep):
                    return d + src[len(s):]
            if can_read(src, p.uid, p.gid):
                return src
            d = os.path.join(stage, "ro", str(len(maps)))
            maps.append((src, d))
            p.binds.append([src, len(maps) - 1])
            return d + ""

        if not real_python.startswith(prefix + os.sep):
            raise RuntimeError(f"the interpreter {real_python} is not inside its prefix {prefix}")
        new_prefix = reach(prefix)
        p.child_python = new_prefix + real_python[len(prefix):]
        p.child_path = [reach(os.path.realpath(x)) for x in path]
        p.child_packages = {k: reach(v) for k, v in packages.items()}
    return p


# -- the launcher: runs as PID 1 of the namespace (or as a subreaper), never runs student code ------
_libc = None


def _lib():
    global _libc
    if _libc is None:
        _libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        _libc.mount.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_ulong, ctypes.c_char_p]
    return _libc


MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC = 1, 2, 4, 8
MS_REMOUNT, MS_NOATIME, MS_NODIRATIME, MS_BIND, MS_REC = 32, 1024, 2048, 4096, 16384
MS_RELATIME, MS_STRICTATIME = 1 << 21, 1 << 24
_OPT_FLAGS = {"nosuid": MS_NOSUID, "nodev": MS_NODEV, "noexec": MS_NOEXEC, "noatime": MS_NOATIME,
              "nodiratime": MS_NODIRATIME, "relatime": MS_RELATIME, "strictatime": MS_STRICTATIME}
PR_SET_PDEATHSIG, PR_SET_CHILD_SUBREAPER = 1, 36


def _mount(src, target, fstype, flags, data=None):
    r = _lib().mount(src.encode() if src else None, target.encode(), fstype.encode() if fstype else None,
                     flags, data.encode() if data else None)
    if r != 0:
        e = ctypes.get_errno()
        raise OSError(e, f"mount {target}: {os.strerror(e)}")


def _prctl(option, arg):
    _lib().prctl(option, ctypes.c_ulong(arg), 0, 0, 0)


def _mounts():
    """(mount point, per-mount options) of every mount this namespace sees, from mountinfo."""
    out = []
    with open("/proc/self/mountinfo") as f:
        for line in f:
            parts = line.split()
            mp = parts[4].encode().decode("unicode_escape") if "\\" in parts[4] else parts[4]
            out.append((mp, parts[5].split(",")))
    return out


def _log(msg: str) -> None:
    try:
        os.write(2, f"labkit sandbox: {msg}\n".encode())
    except OSError:
        pass


def _isolate(cfg: dict) -> str:
    """Mounts of the root / userns modes; returns the child's working folder."""
    stage = cfg["stage"]
    lim = cfg["limits"]
    # the child's tmpfs: its working folder, and the read-only binds of what it needs
    _mount("labkit-sandbox", stage, "tmpfs", MS_NOSUID | MS_NODEV, f"size={lim['workdir_size']},mode=0755")
    work = os.path.join(stage, "work")
    os.mkdir(work, 0o700)
    if cfg["mode"] == "root":
        os.chown(work, cfg["uid"], cfg["gid"])
    # hide first: the binds below copy the mount tree as it is then, hidden folders included
    for h in cfg["hide"]:
        try:
            if os.path.isdir(h):
                _mount("labkit-hidden", h, "tmpfs", MS_NOSUID | MS_NODEV | MS_RDONLY, "size=4k,mode=0555")
            else:
                _mount("/dev/null", h, None, MS_BIND)
        except OSError as e:
            _log(f"cannot hide {h}: {e}")
            raise SystemExit(70)
    if cfg["binds"]:
        os.mkdir(os.path.join(stage, "ro"), 0o755)
    for src, i in cfg["binds"]:
        dst = os.path.join(stage, "ro", str(i))
        os.mkdir(dst, 0o755)
        _mount(src, dst, None, MS_BIND | MS_REC)
        _mount("", dst, None, MS_REMOUNT | MS_BIND | MS_RDONLY)
    # everything else read-only: the child may write its working folder and nothing else
    for mp, opts in _mounts():
        if mp == stage or mp.startswith(stage + os.sep) or "ro" in opts:
            continue
        flags = MS_REMOUNT | MS_BIND | MS_RDONLY
        for o in opts:
            flags |= _OPT_FLAGS.get(o, 0)
        try:
            _mount("", mp, None, flags)
        except OSError as e:
            if mp in WORLD_WRITABLE or mp == "/":
                _log(f"cannot make {mp} read-only: {e}")
                raise SystemExit(70)
    return work


def _set_limits(lim: dict, base_tasks: int) -> None:
    def cap(which, value):
        try:
            resource.setrlimit(which, (value, value))
        except (ValueError, OSError):
            pass

    cap(resource.RLIMIT_AS, int(lim["memory"]))
    cap(resource.RLIMIT_CPU, int(lim["cpu"]))
    cap(resource.RLIMIT_FSIZE, int(lim["file_size"]))
    cap(resource.RLIMIT_NOFILE, int(lim["open_files"]))
    cap(resource.RLIMIT_CORE, 0)
    cap(resource.RLIMIT_NPROC, base_tasks + int(lim["processes"]))


def _user_tasks(uid: int) -> int:
    """Processes and threads the user runs now (RLIMIT_NPROC counts them all)."""
    n = 0
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            st = os.stat(f"/proc/{d}")
            if st.st_uid == uid:
                n += len(os.listdir(f"/proc/{d}/task"))
        except OSError:
            continue
    return n


def _descendants(root: int) -> list:
    """Every process whose chain of parents leads to ``root`` (a scan of /proc)."""
    parent = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    parent[int(d)] = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    out, frontier = [], {root}
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier]
        out.extend(kids)
        frontier = set(kids)
    return out


def _kill_all() -> None:
    """Plain mode: kill every descendant (orphans were re-parented to this subreaper) and reap them."""
    me = os.getpid()
    t_end = time.monotonic() + 10
    while time.monotonic() < t_end:
        pids = _descendants(me)
        if not pids:
            break
        for p in pids:
            try:
                os.kill(p, signal.SIGKILL)
            except OSError:
                pass
        _reap_nowait()
        time.sleep(0.01)
    _reap_nowait()


def _reap_nowait() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def _exec_child(cfg: dict, work: str) -> None:
    """In the forked process: limits, then the child interpreter as the sandbox user."""
    os.chdir(work)
    if cfg["mode"] == "plain":
        os.setsid()
    # root: the parent counted the sandbox user's processes; userns: a fresh namespace counts from
    # zero; plain: the user's own processes, counted here
    base = cfg["base_tasks"] if cfg["mode"] == "root" else _user_tasks(os.getuid()) if cfg["mode"] == "plain" else 0
    _set_limits(cfg["limits"], base)
    env = dict(cfg["env"], HOME=work, TMPDIR=work)
    child = [cfg["child_python"], "-I", "-S", "-B", "-c", CHILD_BOOT,
             json.dumps({"path": cfg["child_path"], "packages": cfg["child_packages"]})]
    drop = []
    if cfg["mode"] == "root":
        drop = [cfg["setpriv"], f"--reuid={cfg['uid']}", f"--regid={cfg['gid']}", "--clear-groups",
                "--no-new-privs", "--inh-caps=-all", "--bounding-set=-all", "--"]
    elif cfg["mode"] == "userns":
        drop = [cfg["setpriv"], "--no-new-privs", "--inh-caps=-all", "--bounding-set=-all",
                "--securebits=+noroot,+noroot_locked,+no_setuid_fixup,+no_setuid_fixup_locked", "--"]
    argv = drop + ["/usr/bin/env", "-i"] + [f"{k}={v}" for k, v in env.items()] + child
    os.execv(argv[0], argv)


class _Stop(Exception):
    """SIGTERM / SIGINT / SIGHUP: stop the child (and, in plain mode, every descendant)."""


def main(cfg_text: str) -> None:
    """The launcher (see the module docstring); exits with the child's exit status."""
    cfg = json.loads(cfg_text)

    def on_signal(signum, frame):
        raise _Stop()

    for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(s, on_signal)
    code = 0
    try:
        if cfg["mode"] == "plain":
            _prctl(PR_SET_CHILD_SUBREAPER, 1)
            _prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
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
    except (_Stop, ChildProcessError):
        code = 143
    finally:
        for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
        if cfg["mode"] == "plain":
            _kill_all()
    # root / userns: this is PID 1; its exit kills every process left in the namespace
    os._exit(code)
