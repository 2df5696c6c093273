"""Compile generated C kernels with cffi and cache the resulting extension modules.

``load_module(name, c_source, cdef)`` returns a loaded cffi out-of-line module
(``.ffi`` / ``.lib``).  Builds are keyed by a SHA-256 over everything that can
change the binary (source, declarations, compiler and its version, flags,
Python ABI, machine, cffi and ancfgen versions) and stored under the cache
directory::

    <cache>/<key>/            one complete entry (published atomically)
        <module>.<EXT_SUFFIX>   the extension module
        <name>.c                the C source as given, for debugging
        key.json                the key's inputs, so a cache miss can be explained
        build.log               compiler output of the build
        COMPLETE                "<sha256>  <so filename>  <size>  <hmac>", written last
    <cache>/<key>.lock        flock()ed while building (never deleted, see _file_lock)
    <cache>/failed/<key>/     build.log, <name>.c and key.json of the last failed build
    <cache>/.signing-key      a random per-cache secret (mode 0600)

Trust: an entry is loaded only if this process could have built it.  The cache root, the entry,
its COMPLETE and its .so must be owned by the current user and not group- or world-writable,
and COMPLETE must carry an HMAC-SHA256 (keyed with ``.signing-key``, readable only by its owner)
over the key, the .so's name, size and SHA-256.  So a planted entry (its SHA-256 is easy to
recompute, its HMAC is not) or a damaged one (a truncated .so would kill the process with a bus
error when mapped) is rebuilt instead of loaded.  A cache root that is not private (owned by
another user, or group/world-writable) is not used at all: the kernels are built in a private
per-user directory instead, with a warning that says why (see ``_usable_root``).

The build runs in a child interpreter (``sys.executable -c ...``) with stdout and
stderr captured into ``build.log``: cffi/setuptools print via the real file
descriptors and ``chdir`` the process while compiling, so doing it in-process
would mean process-global fd and cwd juggling that is unsafe with threads.

Deliberately free of sympy: this is imported by simulations that only load
already-generated kernels.
"""
from __future__ import annotations

import functools
import hashlib
import hmac
import importlib.util
import json
import logging
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import time
import uuid
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator, Sequence

import cffi

try:  # the package-wide error root may not exist (yet)
    from ..errors import AncfgenError as _ErrorRoot
except ImportError:
    _ErrorRoot = RuntimeError

__all__ = [
    "DEFAULT_FLAGS",
    "CompileError",
    "CompilerNotFoundError",
    "KernelBuildError",
    "KernelLoadError",
    "CacheError",
    "LoadedModule",
    "load_module",
    "resolve_cache_dir",
]

log = logging.getLogger("ancfgen")

#: Compiler flags used for every build; ``extra_flags`` are appended.  They are
#: applied to the whole cffi translation unit (wrapper included): cffi's wrapper
#: code was verified to compile warning-free under -Wall -Werror -std=c99
#: (gcc 12, cffi 2.1, CPython 3.11), so no separate check compile is needed.
DEFAULT_FLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-fno-math-errno", "-std=c99", "-Wall", "-Werror")

_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_HEX64 = re.compile(r"[0-9a-f]{64}")
_MAX_NAME = 128
_KEY_FORMAT = 2  # bump when the entry layout or key recipe changes (2: signed COMPLETE)
_MARKER = "COMPLETE"
_TRUST_KEY = ".signing-key"
_ENV = "ANCFGEN_CACHE_DIR"
# Generated kernels call sin/cos/sqrt...; the interpreter usually has libm
# loaded already, but linking it explicitly does not rely on that.
_LIBRARIES: tuple[str, ...] = () if sys.platform == "win32" else ("m",)
# Environment variables distutils/setuptools consult when compiling and linking.
_BUILD_ENV_VARS = ("CC", "CFLAGS", "CPPFLAGS", "LDSHARED", "LDFLAGS")

# Paths of extension modules loaded by this process.  Python cannot unload an
# extension and returns the already-initialised one for the same path anyway.
_LOADED: dict[str, ModuleType] = {}


# Always a RuntimeError too, so `except RuntimeError` behaves the same either way.
_ERROR_BASES = (_ErrorRoot,) if issubclass(_ErrorRoot, RuntimeError) else (_ErrorRoot, RuntimeError)


class KernelBuildError(*_ERROR_BASES):  # type: ignore[misc]
    """Base class of errors raised while building or loading a kernel."""


class CompilerNotFoundError(KernelBuildError):
    """No C compiler is available."""


class CompileError(KernelBuildError):
    """The C compiler (or cffi) failed; ``log_path`` holds the full build log."""

    def __init__(self, message: str, *, log_path: Path, first_error: str) -> None:
        super().__init__(message)
        self.log_path = log_path
        self.first_error = first_error


class KernelLoadError(KernelBuildError):
    """A freshly built extension module could not be imported."""


class CacheError(KernelBuildError):
    """The kernel cache directory cannot be used (not a directory, not writable, or not private
    and no private fallback either); the message names the path and ``ANCFGEN_CACHE_DIR``."""


class LoadedModule:
    """A compiled kernel module: its cffi ``ffi`` and ``lib`` plus cache metadata.

    (A plain class rather than a dataclass: importing dataclasses costs ~5 ms,
    a tenth of the warm-load budget.)
    """

    __slots__ = ("name", "ffi", "lib", "path", "key", "cache_hit", "module")

    def __init__(self, *, name: str, ffi: Any, lib: Any, path: Path, key: str, cache_hit: bool,
                 module: ModuleType) -> None:
        self.name = name
        self.ffi = ffi
        self.lib = lib
        self.path = path
        self.key = key
        self.cache_hit = cache_hit
        self.module = module

    def __repr__(self) -> str:
        return f"LoadedModule(name={self.name!r}, path={str(self.path)!r}, cache_hit={self.cache_hit})"


def resolve_cache_dir(cache_dir: str | os.PathLike[str] | None = None) -> Path:
    """Cache root: the argument, else ``$ANCFGEN_CACHE_DIR``, else the XDG cache dir."""
    if cache_dir is not None:
        root = Path(cache_dir)
    elif os.environ.get("ANCFGEN_CACHE_DIR"):
        root = Path(os.environ["ANCFGEN_CACHE_DIR"])
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        # The XDG spec says relative values are invalid and must be ignored.
        base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
        root = base / "ancfgen"
    # Absolute, because the build child runs in another working directory.
    return Path(os.path.abspath(os.path.expanduser(root)))


def load_module(
    name: str,
    c_source: str,
    cdef: str,
    *,
    extra_flags: Sequence[str] = (),
    libraries: Sequence[str] = (),
    cache_dir: str | os.PathLike[str] | None = None,
    verbose: bool = False,
) -> LoadedModule:
    """Return the compiled cffi module for ``c_source``, building it if not cached.

    ``name`` must be a C identifier; ``cdef`` holds the declarations passed to
    ``ffi.cdef``; ``libraries`` are linked besides libm (e.g. ``("cholmod",)``).
    ``verbose`` echoes the build log to stderr after a build.
    """
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        raise ValueError(f"kernel name {name!r} is not a C identifier (must match ^[A-Za-z_][A-Za-z0-9_]*$)")
    if len(name) > _MAX_NAME:  # the module file _ancfgen_<name>_<key16><EXT_SUFFIX> must stay < 255 bytes
        raise ValueError(f"kernel name {name[:40]!r}… is {len(name)} characters long; at most {_MAX_NAME} are allowed")
    if isinstance(extra_flags, (str, bytes)):
        # A lone string would otherwise be split into one-character flags.
        raise TypeError("extra_flags must be a sequence of strings, not a string")
    flags = [*DEFAULT_FLAGS, *(str(f) for f in extra_flags)]
    libs = [*_LIBRARIES, *(str(x) for x in libraries)]
    root = _usable_root(resolve_cache_dir(cache_dir))
    cc = _compiler_command()
    inputs = _key_inputs(name, c_source, cdef, cc, flags, libs)
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    modname = f"_ancfgen_{name}_{key[:16]}"
    entry = root / key

    t0 = time.perf_counter()
    secret = _trust_secret(root)
    module, _ = _try_load(entry, modname, key, secret)
    if module is not None:
        log.debug("cache hit for %s (key %s) in %.1f ms", name, key[:16], 1e3 * (time.perf_counter() - t0))
        return _result(name, module, key, cache_hit=True)

    with _file_lock(root / f"{key}.lock", name):
        # Another process may have built it while we waited for the lock.
        module, problem = _try_load(entry, modname, key, secret)
        if module is not None:
            log.debug("cache hit for %s (key %s) after waiting for the build lock", name, key[:16])
            return _result(name, module, key, cache_hit=True)
        if problem is not None:
            log.warning("cache entry %s for %s is corrupt (%s); rebuilding it", entry, name, problem)
        try:
            _build(root, entry, key, modname, name, c_source, cdef, flags, inputs, verbose, secret)
        except PermissionError as exc:
            raise _cache_error(root, f"cannot write there ({exc.strerror})") from None
        module, problem = _try_load(entry, modname, key, secret)
        if module is None:
            raise KernelLoadError(f"freshly built kernel {name} ({entry}) cannot be loaded: {problem}")
    return _result(name, module, key, cache_hit=False)


def _result(name: str, module: ModuleType, key: str, *, cache_hit: bool) -> LoadedModule:
    return LoadedModule(name=name, ffi=module.ffi, lib=module.lib, path=Path(module.__file__ or ""),
                        key=key, cache_hit=cache_hit, module=module)


# --------------------------------------------------------------------------- key

def _compiler_command() -> str:
    """The C compiler command distutils will use (``$CC`` wins over sysconfig)."""
    if "CC" in os.environ:
        return os.environ["CC"]
    return sysconfig.get_config_var("CC") or "cc"


@functools.lru_cache(maxsize=None)
def _compiler_version(cc: str) -> str:
    """``<cc> --version`` output; raises CompilerNotFoundError if cc is not on PATH."""
    argv = shlex.split(cc)
    exe = shutil.which(argv[0]) if argv else None
    if exe is None:
        looked_for = argv[0] if argv else cc
        raise CompilerNotFoundError(
            f"no C compiler found (looked for {looked_for!r}): install gcc, e.g. "
            "`apt-get install gcc python3-dev` or `conda install gcc`; or set CC"
        )
    try:
        proc = subprocess.run([*argv, "--version"], stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, errors="replace", timeout=60, env=_c_locale_env())
    except (OSError, subprocess.SubprocessError) as exc:
        raise CompilerNotFoundError(f"C compiler {cc!r} ({exe}) cannot be run: {exc}; install gcc or set CC") from exc
    # Some compilers print the version to stderr; keep both, and the exit code.
    return f"{exe}\nrc={proc.returncode}\n{proc.stdout}{proc.stderr}".strip()


def _package_version() -> str:
    try:
        import ancfgen  # lazily: the top-level package may still be importing us
        return str(ancfgen.__version__)
    except Exception:  # any failure here must not prevent compiling
        return "unknown"


def _key_inputs(name: str, c_source: str, cdef: str, cc: str, flags: list[str],
                libs: list[str]) -> dict[str, Any]:
    """Everything that can change the built binary, as a JSON-able dict."""
    return {
        "format": _KEY_FORMAT,
        # The module name is compiled into the binary (PyInit_<modname>).
        "name": name,
        "c_source_sha256": hashlib.sha256(c_source.encode()).hexdigest(),
        "cdef_sha256": hashlib.sha256(cdef.encode()).hexdigest(),
        "compiler": cc,
        "compiler_version": _compiler_version(cc),
        "flags": flags,
        "libraries": libs,
        "build_env": {v: os.environ.get(v) for v in _BUILD_ENV_VARS},
        "sysconfig": {v: sysconfig.get_config_var(v) for v in ("CFLAGS", "CCSHARED", "LDSHARED")},
        "ext_suffix": sysconfig.get_config_var("EXT_SUFFIX"),
        "soabi": sysconfig.get_config_var("SOABI"),
        "machine": platform.machine(),
        "cffi_version": cffi.__version__,
        "ancfgen_version": _package_version(),
    }


# ------------------------------------------------------------------------ load

def _try_load(entry: Path, modname: str, key: str, secret: bytes) -> tuple[ModuleType | None, str | None]:
    """Load a complete, intact entry that this user built.  Returns (module, None), or (None,
    problem); problem is None when the entry simply does not exist."""
    try:
        st = os.lstat(entry)
    except FileNotFoundError:
        return None, None
    except OSError as exc:
        return None, f"entry unreadable: {exc}"
    problem = _not_private(st, "the entry", directory=True)
    if problem:
        return None, problem
    try:
        fd = os.open(entry / _MARKER, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        return None, "completion marker missing"
    except OSError as exc:
        return None, f"completion marker unreadable: {exc}"
    with os.fdopen(fd, "rb") as f:
        problem = _not_private(os.fstat(f.fileno()), "its completion marker")
        marker = f.read(4096).decode("ascii", errors="replace")
    if problem:
        return None, problem
    fields = marker.strip().split("  ")
    if (len(fields) != 4 or not _HEX64.fullmatch(fields[0]) or not _HEX64.fullmatch(fields[3])
            or "/" in fields[1] or os.sep in fields[1] or not fields[2].isascii() or not fields[2].isdigit()):
        return None, "completion marker malformed"
    digest, soname, size, mac = fields[0], fields[1], int(fields[2]), fields[3]
    # The signature first: it is what an attacker (or a damaged disk) cannot recompute.
    if not hmac.compare_digest(mac, _sign(secret, key, soname, size, digest)):
        return None, "completion marker not signed by this cache (not built here, or damaged)"
    so = entry / soname
    try:
        fd = os.open(so, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        return None, f"{soname} missing"
    except OSError as exc:
        return None, f"{soname} unreadable: {exc}"
    with os.fdopen(fd, "rb") as f:
        fst = os.fstat(f.fileno())
        problem = _not_private(fst, soname)
        if problem:
            return None, problem
        if fst.st_size != size:  # a truncated .so would be mapped past its end: SIGBUS
            return None, f"{soname} has {fst.st_size} bytes, {size} were recorded when it was built"
        h = hashlib.sha256()
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    if h.hexdigest() != digest:
        return None, f"{soname} does not match its recorded SHA-256"
    path = str(so)
    if path in _LOADED:
        return _LOADED[path], None
    try:
        spec = importlib.util.spec_from_file_location(modname, path)
        if spec is None or spec.loader is None:
            return None, f"{soname} is not importable as {modname}"
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        module.ffi, module.lib  # a non-cffi module here means the entry is bogus
    except (ImportError, OSError, AttributeError) as exc:
        return None, f"import failed: {exc}"
    _LOADED[path] = module
    return module, None


def _sign(secret: bytes, key: str, soname: str, size: int, digest: str) -> str:
    return hmac.new(secret, f"{key}\0{soname}\0{size}\0{digest}".encode(), hashlib.sha256).hexdigest()


# ----------------------------------------------------------------------- trust

def _not_private(st: os.stat_result, what: str, *, directory: bool = False) -> str | None:
    """Why a file (or directory) with this stat is not one only this user can have written, or None."""
    import stat

    if stat.S_ISLNK(st.st_mode):
        return f"{what} is a symbolic link"
    if directory != stat.S_ISDIR(st.st_mode):
        return f"{what} is not a {'directory' if directory else 'regular file'}"
    if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
        return f"{what} is owned by uid {st.st_uid}, not by you (uid {os.geteuid()})"
    if st.st_mode & 0o022:
        return f"{what} is group- or world-writable (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def _cache_error(root: Path, why: str) -> CacheError:
    return CacheError(f"kernel cache {root}: {why}; set {_ENV} to a directory of your own "
                      f"(e.g. export {_ENV}=$HOME/.cache/ancfgen)")


def _fallback_root() -> Path:
    """A per-user directory for when the configured cache is not private."""
    import tempfile

    uid = os.geteuid() if hasattr(os, "geteuid") else os.getpid()
    return Path(tempfile.gettempdir()) / f"ancfgen-cache-{uid}"


_ROOTS: dict[Path, Path] = {}  # configured root → root in use (checked once per process)


def _usable_root(root: Path) -> Path:
    """``root`` if it is (or can be made) a private directory of this user; else a private
    per-user fallback, with a warning that says why; else a CacheError."""
    hit = _ROOTS.get(root)
    if hit is not None:
        return hit
    problem = _prepare_private(root)
    use = root
    if problem is not None:
        if problem.startswith("!"):  # cannot be created or used at all: the user must act
            raise _cache_error(root, problem[1:])
        use = _fallback_root()
        again = _prepare_private(use)
        if again is not None:
            raise _cache_error(root, f"{problem}, and the private fallback {use} cannot be used either "
                                     f"({again.lstrip('!')})")
        log.warning("kernel cache %s is not used: %s (a cache may be shared only by processes of one user); "
                    "building kernels in the private directory %s instead. Set %s to a directory of your own.",
                    root, problem, use, _ENV)
    _ROOTS[root] = use
    return use


def _prepare_private(root: Path) -> str | None:
    """Create ``root`` (mode 0755) if needed.  None when it is private to this user; a reason when
    it is not; a reason starting with "!" when it cannot be used at all (a file, not writable)."""
    try:
        # explicit mode: a umask of 002 would otherwise make the root group-writable, i.e. untrusted
        os.makedirs(root, mode=0o755, exist_ok=True)
    except FileExistsError:
        return "!the path exists and is not a directory"
    except OSError as exc:
        return f"!it cannot be created ({exc.strerror})"
    st = os.stat(root)  # a symlinked root (~/.cache → /scratch/...) is fine if its target is private
    import stat

    if not stat.S_ISDIR(st.st_mode):
        return "!the path exists and is not a directory"
    problem = _not_private(st, "the directory", directory=True)
    if problem is None and not os.access(root, os.W_OK | os.X_OK):
        return "!it is not writable"
    return problem


def _trust_secret(root: Path) -> bytes:
    """The cache's signing key (``.signing-key``, 32 random bytes, mode 0600), created on first use.
    A key that is not private is replaced, which invalidates every entry signed with it."""
    path = root / _TRUST_KEY
    for _ in range(3):
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        except FileNotFoundError:
            fd = None
        except OSError:
            fd = -1  # e.g. a symlink planted there: replace it
        if fd is not None and fd >= 0:
            with os.fdopen(fd, "rb") as f:
                st = os.fstat(f.fileno())
                data = f.read(64)
            if _not_private(st, _TRUST_KEY) is None and not st.st_mode & 0o077 and len(data) == 32:
                return data
            log.warning("kernel cache %s: %s is not a private 32-byte key; replacing it (its entries are rebuilt)",
                        root, path)
        tmp = root / f".signing-key.{uuid.uuid4().hex[:8]}"
        try:
            wfd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
            with os.fdopen(wfd, "wb") as f:
                f.write(os.urandom(32))
                f.flush()
                os.fsync(f.fileno())
            if fd is None:
                try:  # link, not rename: two processes creating the key at once agree on one
                    os.link(tmp, path)
                except FileExistsError:
                    pass
            else:
                os.replace(tmp, path)
        except OSError as exc:
            raise _cache_error(root, f"cannot write its key {path} ({exc.strerror})") from None
        finally:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    raise _cache_error(root, f"its key {path} keeps changing")


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# ----------------------------------------------------------------------- build

@contextmanager
def _file_lock(path: Path, name: str) -> Iterator[None]:
    """Exclusive flock; the kernel drops it if the holder dies.

    The lock file is never deleted: unlinking a flock file lets a waiter lock
    the orphaned inode while a newcomer locks a new one.
    """
    import fcntl  # POSIX only; imported here so the fast path works without it

    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
    except OSError as exc:
        raise _cache_error(path.parent, f"cannot create the lock file {path.name} ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log.info("waiting for another process building %s (%s)", name, path)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


# Runs in a child interpreter; argv[1] is the JSON job file.  Only stdlib and cffi.
_CHILD_SCRIPT = r"""
import json, os, signal, sys, traceback
with open(sys.argv[1], encoding="utf-8") as f:
    job = json.load(f)
# If the loader dies (even by SIGKILL), take the compiler down with us: it runs in our process
# group (we are a session leader), so killing the group stops gcc/cc1 too.
signal.signal(signal.SIGTERM, lambda *a: os.killpg(0, signal.SIGKILL))
try:
    import ctypes
    ctypes.CDLL(None).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG (Linux)
except Exception:
    pass
if os.getppid() != job["parent"]:  # the loader died before prctl took effect
    os.killpg(0, signal.SIGKILL)
try:
    import cffi
    ffi = cffi.FFI()
    ffi.cdef(job["cdef"])
    ffi.set_source(job["modname"], job["source"], extra_compile_args=job["flags"],
                   libraries=job["libraries"])
    so = ffi.compile(tmpdir=job["tmpdir"], verbose=True)
except BaseException:
    traceback.print_exc()
    sys.exit(1)
with open(job["result"], "w", encoding="utf-8") as f:
    f.write(so)
"""


def _c_locale_env() -> dict[str, str]:
    # English diagnostics, so "error:" can be found and --version is stable.
    env = dict(os.environ, LC_ALL="C")
    env.pop("LANGUAGE", None)
    return env


def _build(root: Path, entry: Path, key: str, modname: str, name: str, c_source: str, cdef: str,
           flags: list[str], inputs: dict[str, Any], verbose: bool, secret: bytes) -> None:
    """Build into a private directory and publish it as ``entry``.  Caller holds the lock."""
    # Holding the key's lock, any staging dir of this key is a dead builder's leftover.
    import tempfile  # only needed when building; keeps the warm path's imports small

    for stale in root.glob(f".tmp-{key[:16]}-*"):
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:16]}-", dir=root))  # same fs → atomic rename
    os.chmod(staging, 0o755)  # mkdtemp's 0700 would hide the entry from other users of a shared cache
    try:
        work = staging / "build"
        work.mkdir()
        job = work / "job.json"
        result = work / "result.txt"
        # #line makes compiler diagnostics point at the kernel's own line numbers.
        # What follows the kernel is cffi's wrapper; its lines are counted from the
        # kernel's end, so point readers at the generated file (kept on failure).
        source = f'#line 1 "{name}.c"\n{c_source}\n#line 1 "{modname}.cffi-wrapper.c"\n'
        job.write_text(json.dumps({
            "cdef": cdef, "modname": modname, "source": source, "flags": flags,
            "libraries": inputs["libraries"], "tmpdir": str(work), "result": str(result), "parent": os.getpid(),
        }), encoding="utf-8")
        (staging / f"{name}.c").write_text(c_source, encoding="utf-8")
        key_json = json.dumps({"key": key, **inputs}, indent=2, sort_keys=True) + "\n"
        (staging / "key.json").write_text(key_json, encoding="utf-8")

        log.info("compiling %s (key %s)", name, key[:16])
        t0 = time.perf_counter()
        env = _c_locale_env()
        env["PYTHONUNBUFFERED"] = "1"  # keep child prints in order with the compiler's output
        proc = _run_build_child([sys.executable, "-c", _CHILD_SCRIPT, str(job)], work, env)
        elapsed = time.perf_counter() - t0
        output = proc.stdout.decode("utf-8", errors="replace")
        build_log = (f"# ancfgen build of {name} (key {key})\n# flags: {shlex.join(flags)}\n"
                     f"# exit status {proc.returncode}, {elapsed:.2f} s\n{output}")
        (staging / "build.log").write_text(build_log, encoding="utf-8")
        if verbose:
            sys.stderr.write(build_log)

        so_built = Path(result.read_text(encoding="utf-8")) if proc.returncode == 0 and result.exists() else None
        if so_built is None or not so_built.is_file():
            failed = _keep_failed(root, key, staging, name, modname)
            first = _first_error(output)
            hint = ""
            if "Python.h" in first:
                hint = " (Python headers missing: install python3-dev / python3-devel)"
            raise CompileError(
                # One line: the CLI prints AncfgenError messages as a single line.
                f"compiling kernel {name} failed: {first}{hint} (build log: {failed / 'build.log'})",
                log_path=failed / "build.log", first_error=first)
        log.info("compiled %s in %.2f s", name, elapsed)

        so = staging / so_built.name
        os.replace(so_built, so)
        shutil.rmtree(work)
        digest = _sha256_file(so)
        for f in staging.iterdir():
            # explicit modes: under a umask of 002 the files would be group-writable, i.e. untrusted
            os.chmod(f, 0o755 if f == so else 0o644)
            _fsync(f)
        # The marker is the last file written: a directory without it is never complete.
        size = so.stat().st_size
        _write_durable(staging / _MARKER, f"{digest}  {so.name}  {size}  {_sign(secret, key, so.name, size, digest)}\n")
        os.chmod(staging / _MARKER, 0o644)
        _fsync(staging)
        _discard(root, entry, key)
        os.replace(staging, entry)
        staging = None
        _fsync(root)
        shutil.rmtree(root / "failed" / key, ignore_errors=True)
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)


def _run_build_child(argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """Run the build child in its own process group; if we are interrupted (KeyboardInterrupt,
    any exception) the whole group, compiler included, is killed rather than left running.  If
    this process is killed outright, the child's parent-death signal does the same (_CHILD_SCRIPT)."""
    import signal

    posix = os.name == "posix"
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=posix)
    try:
        out, _ = proc.communicate()
    except BaseException:
        try:
            os.killpg(proc.pid, signal.SIGKILL) if posix else proc.kill()
        except OSError:
            pass
        proc.wait()
        raise
    return subprocess.CompletedProcess(argv, proc.returncode, out, None)


def _discard(root: Path, entry: Path, key: str) -> None:
    """Remove a stale entry.  Renamed first so that other processes never see a
    half-deleted directory and mapped .so files stay valid (new inode on rebuild)."""
    if not os.path.lexists(entry):
        return
    trash = root / f".trash-{key[:16]}-{uuid.uuid4().hex[:8]}"
    os.replace(entry, trash)
    if trash.is_dir() and not trash.is_symlink():
        shutil.rmtree(trash, ignore_errors=True)
    else:
        trash.unlink()


def _keep_failed(root: Path, key: str, staging: Path, name: str, modname: str) -> Path:
    """Copy the log and inputs of a failed build to ``<cache>/failed/<key>/``."""
    failed = root / "failed" / key
    failed.mkdir(parents=True, exist_ok=True)
    # The cffi-generated file too: errors in the wrapper part are reported against it.
    for fname in ("build.log", f"{name}.c", "key.json", f"build/{modname}.c"):
        src = staging / fname
        fname = os.path.basename(fname)
        if src.exists():
            tmp = failed / f".{fname}.{uuid.uuid4().hex[:8]}"
            shutil.copyfile(src, tmp)
            os.replace(tmp, failed / fname)
    return failed


_ERROR_LINE = re.compile(r"^.*?(?:fatal error|error)\s*:.*$", re.MULTILINE | re.IGNORECASE)


def _first_error(output: str) -> str:
    """The first compiler error line, else the last line (e.g. a Python exception)."""
    m = _ERROR_LINE.search(output)
    if m:
        return m.group(0).strip()
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    return lines[-1] if lines else "no compiler output"


def _write_durable(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def _fsync(path: Path) -> None:
    # Without this a crash after the rename could publish an entry with empty files.
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on directories
    finally:
        os.close(fd)
