"""labkit.outputs: names claimed before the work and exclusively (a staging folder per run and
folder), atomic writes, a failed or
interrupted run leaves nothing behind, every OS error one line naming the path; and the rule that
nothing under labkit/ writes a file any other way."""
from __future__ import annotations

import ast
import errno
import json
import os
import re
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from labkit import outputs

REPO = Path(__file__).resolve().parents[2]


def _leftovers(d: Path) -> list:
    """labkit's temporary, backup and lock files in ``d``."""
    return sorted(p.name for p in d.iterdir() if ".labkit-" in p.name)


# -- claims -----------------------------------------------------------------------------------------
def test_claim_refuses_an_existing_file_without_force(tmp_path):
    p = tmp_path / "a.png"
    p.write_bytes(b"old")
    with pytest.raises(outputs.OverwriteError) as e:
        outputs.claim(p)
    assert str(p) in str(e.value) and "--force" in str(e.value)
    with outputs.allow_overwrite(True):
        assert outputs.claim(p) == p
    assert p.read_bytes() == b"old"  # a claim writes nothing


@pytest.mark.parametrize("kind", ["dir", "fifo", "devnull"])
def test_claim_refuses_what_is_not_a_regular_file_even_with_force(tmp_path, kind):
    p = tmp_path / "a.png"
    if kind == "dir":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    else:
        p.symlink_to("/dev/null")
    with outputs.allow_overwrite(True), pytest.raises(outputs.OutputError) as e:
        outputs.claim(p)
    assert str(p) in str(e.value)
    assert "\n" not in str(e.value)


def test_symlink_out_of_the_folder_is_refused_and_its_target_untouched(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").symlink_to(victim)
    (out / "b.txt").symlink_to(tmp_path / "gone" / "x.txt")  # dangling, also outside
    for name in ("a.txt", "b.txt"):
        with outputs.allow_overwrite(True), pytest.raises(outputs.OutputError, match="symbolic link"):
            outputs.write_text(out / name, "new")
    assert victim.read_text() == "precious"
    assert not (tmp_path / "gone").exists()


def test_a_name_that_is_not_a_file_name(tmp_path):
    for bad in ("", " ", str(tmp_path) + "/."):
        with pytest.raises(outputs.OutputError):
            outputs.claim(bad)


def test_folder_made_by_a_failed_run_is_removed(tmp_path):
    d = tmp_path / "new" / "deeper"
    with pytest.raises(RuntimeError):
        with outputs.session():
            outputs.folder(d)
            outputs.write_text(d / "a.txt", "x")
            raise RuntimeError("the run failed")
    assert not (tmp_path / "new").exists()


def test_a_file_where_the_folder_should_be(tmp_path):
    f = tmp_path / "f"
    f.write_text("keep me")
    with pytest.raises(outputs.OutputError) as e:
        outputs.folder(f)
    assert str(f) in str(e.value)
    with pytest.raises(outputs.OutputError):
        outputs.write_text(f / "a.png", "x")
    assert f.read_text() == "keep me"


def test_proc_and_dev_full_are_one_line(tmp_path):
    for where in ("/proc/self", "/dev/full"):
        with pytest.raises(outputs.OutputError) as e:
            outputs.write_text(Path(where) / "a.png", "x")
        assert where in str(e.value) and "\n" not in str(e.value)


# -- atomic writes ------------------------------------------------------------------------------------
def test_write_replaces_under_force_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "r.json"
    outputs.write_json(p, {"a": 1})
    with outputs.allow_overwrite(True):
        outputs.write_json(p, {"a": 2})
    assert p.read_text() == '{\n  "a": 2\n}\n'
    assert _leftovers(tmp_path) == []


def test_nan_is_not_written_as_json(tmp_path):
    with pytest.raises(ValueError):
        outputs.write_json(tmp_path / "r.json", {"a": float("nan")})
    assert list(tmp_path.iterdir()) == []


def _child(code: str, *args, preexec=None, timeout=60):
    # -B under a limit (preexec): Python writes a .pyc with one unchecked write, so a file-size limit
    # would leave a cut one (of labkit, or of the editable install's finder) that breaks every later import
    flags = ["-B"] if preexec else []
    return subprocess.run([sys.executable, *flags, "-c", textwrap.dedent(code), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, preexec_fn=preexec, cwd=REPO)


def test_file_size_limit_under_force_keeps_the_old_file(tmp_path):
    """RLIMIT_FSIZE: the new content does not fit; the old file stays, whole, and the error is one
    line naming the path."""
    p = tmp_path / "big.bin"
    p.write_bytes(b"old content")

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    r = _child("""
        import sys
        from labkit import outputs
        try:
            with outputs.allow_overwrite(True):
                outputs.write_bytes(sys.argv[1], b"x" * 100000)
        except outputs.OutputError as e:
            print(e)
            sys.exit(2)
    """, p, preexec=limit)
    assert r.returncode == 2, r.stderr
    assert str(p) in r.stdout and "file-size limit" in r.stdout
    assert p.read_bytes() == b"old content"
    assert _leftovers(tmp_path) == []


def test_sigkill_mid_write_keeps_the_old_file_and_the_next_run_cleans_up(tmp_path):
    p = tmp_path / "fig.png"
    p.write_bytes(b"old figure")
    started = tmp_path / "started"
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import sys, time, pathlib
        from labkit import outputs
        def slow(tmp):
            with open(tmp, "wb") as f:
                f.write(b"half of the new")
                f.flush()
                pathlib.Path(sys.argv[2]).write_text("")
                time.sleep(60)
        with outputs.allow_overwrite(True):
            outputs._write(sys.argv[1], slow)
    """), str(p), str(started)], cwd=REPO)
    try:
        for _ in range(600):
            if started.exists():
                break
            time.sleep(0.05)
        assert started.exists()
        proc.kill()
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert p.read_bytes() == b"old figure"
    assert [n[:14] for n in _leftovers(tmp_path)] == [".labkit-stage-"]  # what a killed run leaves
    with outputs.allow_overwrite(True):
        outputs.write_bytes(p, b"new figure")
    assert p.read_bytes() == b"new figure"
    assert _leftovers(tmp_path) == []  # the next run removed the killed run's staging folder


# -- sessions --------------------------------------------------------------------------------------------
def test_failed_run_removes_its_files_and_puts_back_the_replaced_one(tmp_path):
    old = tmp_path / "old.png"
    old.write_bytes(b"the good one")
    outputs.reset_cleanup()
    with pytest.raises(KeyboardInterrupt):
        with outputs.session(), outputs.allow_overwrite(True):
            outputs.write_bytes(tmp_path / "a.png", b"1")
            outputs.write_bytes(tmp_path / "b.png", b"2")
            outputs.write_bytes(old, b"replaced")
            assert old.read_bytes() == b"replaced"
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.png"]
    assert old.read_bytes() == b"the good one"
    assert outputs.last_cleanup() == "removed the 2 figures this run wrote; put back the 1 figure it had replaced"



def test_the_cleanup_line_counts_the_put_back_files_in_the_order_they_were_replaced(tmp_path):
    for name in ("a.png", "b.json"):
        (tmp_path / name).write_text("old")
    outputs.reset_cleanup()
    with pytest.raises(KeyboardInterrupt):
        with outputs.session(), outputs.allow_overwrite(True):
            outputs.write_text(tmp_path / "b.json", "new")
            outputs.write_text(tmp_path / "a.png", "new")
            raise KeyboardInterrupt
    assert [(tmp_path / n).read_text() for n in ("a.png", "b.json")] == ["old", "old"]
    assert outputs.last_cleanup() == "put back the 1 result file and 1 figure it had replaced"


def test_a_file_system_without_hard_links_gets_the_file_renamed_in_place(tmp_path, monkeypatch):
    """_link falls back to a rename (vfat, some FUSE mounts): the file is in place and the write succeeds
    (at f3fb25d the src it had renamed was unlinked after it, and the write failed with the file there)."""
    def no_links(*args, **kwargs):
        raise OSError(errno.EPERM, "hard links not permitted")

    (tmp_path / "old.txt").write_text("old")
    monkeypatch.setattr(os, "link", no_links)
    with outputs.session(), outputs.allow_overwrite(True):
        outputs.write_text(tmp_path / "new.txt", "new")
        outputs.write_text(tmp_path / "old.txt", "replaced")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.txt", "old.txt"]
    assert [(tmp_path / n).read_text() for n in ("new.txt", "old.txt")] == ["new", "replaced"]

def test_a_nested_session_hands_its_stage_to_the_outer_one_in_a_folder_both_write(tmp_path):
    outputs.reset_cleanup()
    with pytest.raises(KeyboardInterrupt):
        with outputs.session():
            outputs.write_text(tmp_path / "outer.txt", "o")
            with outputs.session():
                outputs.write_text(tmp_path / "inner.txt", "i")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []  # the inner one's file and staging folder too
    assert outputs.last_cleanup() == "removed the 2 files this run wrote"

@pytest.mark.parametrize("before", [False, True])
def test_kept_files_survive_a_failed_run_and_the_cleanup_line_names_them(tmp_path, before):
    """A kept file is this run's record (a grade's results.json), new or replacing an earlier one: the
    cleanup line names it (an interrupted grade said "no file was written" beside the results.json)."""
    if before:
        (tmp_path / "results.json").write_text("{}")
    outputs.reset_cleanup()
    with pytest.raises(RuntimeError):
        with outputs.session(), outputs.allow_overwrite(True):
            outputs.write_json(tmp_path / "results.json", {"score": 0}, keep=True)
            outputs.write_text(tmp_path / "other.txt", "x")
            raise RuntimeError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]
    assert json.loads((tmp_path / "results.json").read_text()) == {"score": 0}
    assert outputs.last_cleanup() == f"removed the 1 file this run wrote; kept {tmp_path / 'results.json'} (this " \
                                     f"run's record)"


def test_successful_run_keeps_everything_and_releases_its_claims(tmp_path):
    with outputs.session():
        outputs.claim(tmp_path / "a.png")
        assert [n[:14] for n in _leftovers(tmp_path)] == [".labkit-stage-"]  # the run's claims
        outputs.write_bytes(tmp_path / "a.png", b"1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]


# -- two runs at once ------------------------------------------------------------------------------------
def test_a_claimed_name_is_refused_to_another_process(tmp_path):
    p = tmp_path / "a.png"
    ready = tmp_path / "ready"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent("""
        import sys, time, pathlib
        from labkit import outputs
        with outputs.session():
            outputs.claim(sys.argv[1])
            pathlib.Path(sys.argv[2]).write_text("")
            time.sleep(60)
    """), str(p), str(ready)], cwd=REPO)
    try:
        for _ in range(600):
            if ready.exists():
                break
            time.sleep(0.05)
        assert ready.exists()
        with pytest.raises(outputs.ClaimedError) as e:
            with outputs.session():
                outputs.claim(p)
        assert str(p) in str(e.value) and "another labkit run" in str(e.value)
        holder.kill()
        holder.wait(10)
        with outputs.session():  # the kernel released the killed holder's lock
            outputs.write_bytes(p, b"mine")
        assert p.read_bytes() == b"mine"
    finally:
        if holder.poll() is None:
            holder.kill()


def test_two_plans_into_one_folder_never_both_succeed(tmp_path):
    """The CLI end to end: two `labkit plan --out D` at once; one may write, the other is
    refused (claimed by the first, or existing once the first has finished)."""
    cmd = [sys.executable, "-m", "labkit", "plan", "--ds", "0.01", "--topp-grid", "100", "--out", str(tmp_path),
           "--figures", "phase"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
             for _ in range(2)]
    res = [(p.wait(120), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in res)
    assert codes == [0, 2], res
    err = next(e for rc, e in res if rc == 2).strip()
    assert len(err.splitlines()) == 1 and "planar3r_line_acc_gamma0.8_phase.png" in err, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3r_line_acc_gamma0.8_phase.png"]


@pytest.mark.parametrize("argv, name", [
    (["grade", "--impl", "solutions", "--step", "1", "--results", "{d}/r.json"], "r.json"),
    (["sweep", "--ds", "0.05", "--topp-grid", "50", "--method", "wpv", "--axis", "gamma=0:1:2", "--workers", "1",
      "--out", "{d}/o"], "o"),
    (["release", "--student", "{d}/h"], "h"),
], ids=["grade --results", "sweep --out", "release --student"])
def test_two_runs_of_the_other_commands_never_both_succeed(tmp_path, argv, name):
    """As for plan: two runs at once into one results file, sweep folder or handout; one is
    refused with the name (grade's results.json had no lock: both succeeded)."""
    cmd = [sys.executable, "-m", "labkit", *[a.replace("{d}", str(tmp_path)) for a in argv]]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
             for _ in range(2)]
    res = [(p.wait(300), p.stderr.read()) for p in procs]
    assert sorted(rc for rc, _ in res) == [0, 2], res
    err = next(e for rc, e in res if rc == 2).strip()
    assert len(err.splitlines()) == 1 and name in err and "Traceback" not in err, err
    assert not [p for p in tmp_path.rglob("*") if ".labkit-" in p.name and p.name != outputs.FOLDER_MARK]


# -- interrupts ------------------------------------------------------------------------------------------
def test_sigint_mid_run_exits_130_and_removes_the_runs_files(tmp_path):
    """SIGINT after the names are claimed (the staging folder is there) and before the figures exist: one
    line, exit code 130, nothing of the run left in the folder."""
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "labkit", "plan", "--robot", "lwr4", "--task", "line",
                             "--ds", "0.0005", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            # the readable joint path (seconds): the compiled one can finish the whole run
                            # before a loaded machine lets this loop see the staging folder
                            env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    try:
        for _ in range(1200):
            if out.exists() and any(".labkit-stage-" in n for n in os.listdir(out)):
                break
            time.sleep(0.05)
        assert out.exists(), "the run never claimed its names"
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    assert rc == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("warning:")]
    assert len(lines) == 1 and re.match(r"interrupted(;| \()", lines[0]), err
    assert "Traceback" not in err
    assert not out.exists() or list(out.iterdir()) == []


# -- nothing writes around this module ---------------------------------------------------------------------
#: files allowed to open a file for writing without labkit.outputs, and why
ALLOWED = {
    "labkit/outputs.py": "the module itself",
    "labkit/sim/_bullet.py": "os.devnull, to silence PyBullet's C prints",
    "labkit/cli/runner.py": "file descriptors 0-2 reopened on os.devnull",
    # labkit's own files, not a user's outputs
    "labkit/cachedir.py": "the folder numba's cache goes in (made beside the venv)",
    "labkit/jit.py": "numba's cache folders (one per digest of the compiled sources)",
    "labkit/labbook.py": "the lab book's notebooks generated beside their sources (make lab) or in the handout's staging folder",
    "labkit/bench/grading.py": "scratch submissions in a temporary folder",
    "labkit/grading/runner.py": "a temporary folder for the child",
    "labkit/grading/submission.py": "a submission unpacked into a temporary folder",
    "labkit/sandbox/child.py": "the sandboxed child's own files",
    "labkit/sandbox/launch.py": "the sandbox's folders and its config",
    # outputs with their own atomic writes, not yet through labkit.outputs (issue 11 follow-up)
    "labkit/grading/release.py": "fills the folder of outputs.writing(folder=True) (the handout) and builds "
                                 "the wheel in a scratch folder; the zip goes through outputs.writing",
    "labkit/study/store.py": "a resumable sweep's rows appended and fsynced to files written by outputs (kept on "
                             "interrupt)",
}
_WRITERS = {"savefig", "write_text", "write_bytes", "mkstemp", "NamedTemporaryFile", "mkdtemp", "makedirs",
            "mkdir", "savez", "savetxt", "to_csv", "copyfile", "copy", "copy2", "move", "rename", "replace",
            "symlink_to", "touch", "dump"}


def _offences(path: Path) -> list:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else ""
        if owner == "outputs":
            continue
        if name in _WRITERS:
            if name in ("replace", "copy", "dump") and owner not in ("os", "shutil", "json", "pickle"):
                continue  # str.replace, dict.copy, dataclasses.replace, ...
            if name == "rename" and owner not in ("os", "Path"):
                continue
            bad.append(f"{path.relative_to(REPO)}:{node.lineno}: {owner + '.' if owner else ''}{name}()")
        elif name == "save" and isinstance(f, ast.Attribute) and owner not in ("np", "numpy", "self"):
            bad.append(f"{path.relative_to(REPO)}:{node.lineno}: .save()")
        elif name == "open" and (owner in ("", "os", "io", "gzip", "bz2", "lzma") or isinstance(f, ast.Attribute)):
            mode = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "mode"),
                                                                None)
            if owner == "os" and len(node.args) > 1:
                bad.append(f"{path.relative_to(REPO)}:{node.lineno}: os.open()")
            elif isinstance(mode, ast.Constant) and isinstance(mode.value, str) and set(mode.value) & set("wax+"):
                bad.append(f"{path.relative_to(REPO)}:{node.lineno}: open(..., {mode.value!r})")
            elif mode is not None and not isinstance(mode, ast.Constant):
                bad.append(f"{path.relative_to(REPO)}:{node.lineno}: open() with a computed mode")
    return bad


def test_nothing_under_labkit_writes_around_outputs():
    found = []
    for path in sorted((REPO / "labkit").rglob("*.py")):
        rel = str(path.relative_to(REPO))
        if rel in ALLOWED:
            continue
        found += _offences(path)
    assert not found, "write through labkit.outputs (write_text/write_bytes/write_json/save_figure/save_image/" \
                      "writing/appending), or add the file to ALLOWED with the reason:\n" + "\n".join(found)
    # an exception outlives its reason otherwise (a module moved or no longer writing)
    stale = [rel for rel in ALLOWED if not (REPO / rel).is_file() or not _offences(REPO / rel)]
    assert not stale, f"ALLOWED names files that do not exist or write nothing: {stale}"


def test_the_offence_finder_finds_offences(tmp_path):
    """The scan above is not vacuous: each kind of write it looks for is found."""
    src = REPO / "labkit" / "_offence_probe_test.py"
    code = textwrap.dedent("""
        import json, os, shutil
        from pathlib import Path
        fig.savefig("a.png")
        Path("a").write_text("x")
        open("a", "w")
        open("a", mode="ab")
        img.save("a.png")
        json.dump({}, f)
        os.replace("a", "b")
        shutil.copy("a", "b")
        Path("d").mkdir()
        os.open("a", os.O_WRONLY)
    """)
    try:
        src.write_text(code)
        assert len(_offences(src)) == 10, _offences(src)
    finally:
        src.unlink()


# -- folder outputs (the student handout) ------------------------------------------------------------------
def _folder_run(path, files: dict, fail: bool = False, force: bool = False):
    with outputs.allow_overwrite(force), outputs.session():
        with outputs.writing(path, folder=True) as tmp:
            for name, text in files.items():
                (tmp / name).write_text(text)
        if fail:
            raise RuntimeError("the run failed after the folder was in place")


def test_a_folder_output_is_replaced_whole_and_put_back_when_the_run_fails(tmp_path):
    out = tmp_path / "h"
    _folder_run(out, {"a.txt": "first"})
    assert (out / "a.txt").read_text() == "first" and (out / outputs.FOLDER_MARK).is_file()
    with pytest.raises(outputs.OverwriteError):
        _folder_run(out, {"b.txt": "second"})
    with pytest.raises(RuntimeError):
        _folder_run(out, {"b.txt": "second"}, fail=True, force=True)
    assert sorted(p.name for p in out.iterdir()) == sorted([outputs.FOLDER_MARK, "a.txt"])  # the old one back
    _folder_run(out, {"b.txt": "second"}, force=True)
    assert sorted(p.name for p in out.iterdir()) == sorted([outputs.FOLDER_MARK, "b.txt"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h"]  # no staging, backup or lock left


def test_a_folder_labkit_did_not_write_is_never_replaced(tmp_path, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    (tmp_path / "f").write_text("a file")
    monkeypatch.chdir(tmp_path)
    with outputs.allow_overwrite(True):
        for path, says in ((mine, ".labkit-folder"), (tmp_path / "f", "a file"), (tmp_path, "current folder"),
                           (Path("/"), "not a folder name"), (Path("."), "not a folder name")):
            with pytest.raises(outputs.OutputError) as e:
                outputs.claim(path, folder=True)
            assert says in str(e.value), (path, str(e.value))
    assert (mine / "notes.txt").read_text() == "keep me"


# -- a reserved file (the grader's results.json) -----------------------------------------------------------
def test_a_reserved_file_is_written_whole_and_its_room_taken_before(tmp_path):
    p = tmp_path / "r.json"
    with outputs.session():
        r = outputs.reserve(p, b'{"unfinished": 1}', 4096, keep=True)
        assert r.tmp.stat().st_size == 4096 and not p.exists()  # the room is taken, the name still free
        r.commit(b'{"score": 3}')
    assert p.read_bytes() == b'{"score": 3}'
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.json"]  # no temporary, no lock left


def test_a_folder_of_the_users_made_during_the_work_is_never_removed(tmp_path):
    """The name was free when claimed; a folder the user made there meanwhile stays as it is,
    and the commit says so in one line (the old ResultsFile removed it with rmtree)."""
    p = tmp_path / "r.json"
    with pytest.raises(outputs.OutputError, match="did not write"):
        with outputs.session():
            r = outputs.reserve(p, b"{}", 1024, keep=True)
            p.mkdir()
            (p / "mine.txt").write_text("keep me")
            with outputs.allow_overwrite(True):
                r.commit(b'{"score": 3}')
    assert (p / "mine.txt").read_text() == "keep me"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.json"]


def test_a_folder_labkit_wrote_is_replaced_by_a_file_only_with_force(tmp_path):
    p = tmp_path / "o"
    p.mkdir()
    (p / outputs.FOLDER_MARK).write_text("labkit")
    with pytest.raises(outputs.OutputError, match="labkit wrote"):
        outputs.write_text(p, "x")
    assert p.is_dir()
    with outputs.allow_overwrite(True), outputs.session():
        outputs.write_text(p, "x")
    assert p.read_text() == "x"
    q = tmp_path / "mine"
    q.mkdir()
    with pytest.raises(outputs.OutputError, match="did not write"), outputs.allow_overwrite(True):
        outputs.write_text(q, "x")
    assert q.is_dir()


def test_a_failed_run_puts_back_the_labkit_folder_it_replaced_with_a_file(tmp_path):
    p = tmp_path / "o"
    p.mkdir()
    (p / outputs.FOLDER_MARK).write_text("labkit")
    (p / "a.txt").write_text("old")
    with pytest.raises(RuntimeError), outputs.allow_overwrite(True), outputs.session():
        outputs.write_text(p, "x")
        raise RuntimeError("the run fails after the write")
    assert (p / "a.txt").read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["o"]
