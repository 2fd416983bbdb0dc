"""The kernel's keyrings (keyrings(7)), a store outside the file system: the child inherits the
grader's session keyring, and the user keyrings belong to its uid, so what one grading leaves
there the next one reads. Before the child's interpreter starts the launcher calls
:func:`fresh_session` (a new anonymous session keyring) and :func:`refuse` (a seccomp filter:
``add_key``, ``request_key``, ``keyctl`` and every system call of another ABI fail with ENOSYS).
"""
from __future__ import annotations

import ctypes
import errno
import functools
import os
import platform
import struct

#: machine -> (AUDIT_ARCH_* of its native system calls, (add_key, request_key, keyctl) numbers)
_ARCH = {"x86_64": (0xC000003E, (248, 249, 250)), "aarch64": (0xC00000B7, (217, 218, 219))}
_ARCH["amd64"], _ARCH["arm64"] = _ARCH["x86_64"], _ARCH["aarch64"]
#: x86_64's x32 system calls carry this bit: refused as a whole (no x32 program runs in the child)
X32_BIT = 0x40000000
KEYCTL_JOIN_SESSION_KEYRING = 1

PR_SET_SECCOMP, PR_SET_NO_NEW_PRIVS, SECCOMP_MODE_FILTER = 22, 38, 2
SECCOMP_RET_ALLOW, SECCOMP_RET_ERRNO = 0x7FFF0000, 0x00050000
# classic BPF opcodes: load a word of seccomp_data, jump if equal / greater or equal, return
_LD_W_ABS, _JEQ_K, _JGE_K, _RET_K = 0x20, 0x15, 0x35, 0x06
_NR, _ARCH_OFFSET = 0, 4  # offsets in struct seccomp_data


class KeyringError(OSError):
    """A keyring system call, or installing the filter, failed (errno and what)."""


@functools.cache
def _lib():
    libc = ctypes.CDLL(None, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    return libc


def _native():
    arch = _ARCH.get(platform.machine().lower())
    if arch is None:
        raise KeyringError(errno.ENOSYS, f"no system call numbers known for {platform.machine()}")
    return arch


def fresh_session() -> bool:
    """Join a new anonymous session keyring (keyctl JOIN_SESSION_KEYRING with no name): this
    process no longer possesses the one it inherited. False where keyctl is refused here already
    (then no process here can use the inherited one either)."""
    arch = _ARCH.get(platform.machine().lower())
    if arch is None:
        return False
    if _lib().syscall(ctypes.c_long(arch[1][2]), ctypes.c_long(KEYCTL_JOIN_SESSION_KEYRING), None) >= 0:
        return True
    e = ctypes.get_errno()
    if e in (errno.ENOSYS, errno.EPERM):
        return False
    raise KeyringError(e, f"keyctl(join session keyring): {os.strerror(e)}")


def filter_program() -> bytes:
    """The seccomp filter (struct sock_filter[]): system calls of another ABI (i386 through
    ``int 0x80``, x32) and the three keyring calls fail with ENOSYS; everything else is allowed."""
    audit_arch, calls = _native()
    deny = SECCOMP_RET_ERRNO | errno.ENOSYS

    def op(code, k, jt=0, jf=0):
        return struct.pack("=HBBI", code, jt, jf, k)

    prog = [op(_LD_W_ABS, _ARCH_OFFSET), op(_JEQ_K, audit_arch, jt=1), op(_RET_K, deny), op(_LD_W_ABS, _NR)]
    checks = [(_JGE_K, X32_BIT)] if audit_arch == _ARCH["x86_64"][0] else []
    checks += [(_JEQ_K, nr) for nr in calls]
    prog += [op(code, k, jt=len(checks) - i) for i, (code, k) in enumerate(checks)]  # each to the final "deny"
    prog += [op(_RET_K, SECCOMP_RET_ALLOW), op(_RET_K, deny)]
    return b"".join(prog)


def refuse() -> bool:
    """Install :func:`filter_program` for this process and all it starts (no_new_privs first, as
    the kernel asks of a process without CAP_SYS_ADMIN). False where seccomp filters are not
    available (the reason is for the caller to log)."""
    try:
        code = filter_program()
    except KeyringError:
        return False
    lib = _lib()
    if lib.prctl(PR_SET_NO_NEW_PRIVS, ctypes.c_ulong(1), ctypes.c_ulong(0), ctypes.c_ulong(0), ctypes.c_ulong(0)):
        return False

    class SockFprog(ctypes.Structure):
        _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_char_p)]

    prog = SockFprog(len(code) // 8, code)
    if lib.prctl(PR_SET_SECCOMP, ctypes.c_ulong(SECCOMP_MODE_FILTER), ctypes.byref(prog), ctypes.c_ulong(0),
                 ctypes.c_ulong(0)):
        e = ctypes.get_errno()
        if e in (errno.EINVAL, errno.ENOSYS):  # a kernel without CONFIG_SECCOMP_FILTER
            return False
        raise KeyringError(e, f"seccomp filter: {os.strerror(e)}")
    return True


def filters_available() -> bool:
    """Whether :func:`refuse` can work here (seccomp filters, known system call numbers)."""
    return platform.machine().lower() in _ARCH and os.path.exists("/proc/sys/kernel/seccomp/actions_avail")


def describe() -> str:
    """What the child gets of the keyrings, for the report's isolation line."""
    if filters_available():
        return "no kernel keyrings (keyctl refused)"
    return "a session keyring of its own, but the user keyrings of its uid shared (no seccomp filters here)"
