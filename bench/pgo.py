#!/usr/bin/env python3
"""Profile-guided builds of the core's examples (for the benchmarks) and of the Python package:
an instrumented build runs a training workload (for the examples
`crates/qcsmooth-core/examples/pgo_train.rs`, inputs of its own, not the benchmarks'), its
profile is merged with the `llvm-profdata` of the LLVM version rustc uses, and the release
build then uses that profile.

Usage: python bench/pgo.py profile    (writes target/pgo/qcsmooth.profdata, prints its path)
       python bench/pgo.py examples   (also builds the core's examples with it, prints their folder)
       python bench/pgo.py package    (the Python package, trained on bench/pgo_train.py)

`package` installs the package into the environment of the Python that runs it, with that
environment's maturin: an instrumented build runs the package's own training workload
(`bench/pgo_train.py`, through its public API), and the package is rebuilt with that profile
(a profile of the core's examples does not apply there: cargo builds the core with other
dependency features for the examples, so its symbols differ). It checks the training
workload's digest of its results against the plain build's, and reinstalls the plain build if
they differ or any step fails.

Needs `llvm-profdata` of rustc's LLVM major version (`rustc -vV`), e.g. from the `llvm-22`
Debian package for LLVM 22; without it the commands exit with status 2 and say what is
missing. The profile changes which code is inlined and how it is laid out, not what it
computes: `examples` checks that the training workload's digest of its results, bit for bit,
is the plain release build's, and fails otherwise.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PGO = ROOT / "target" / "pgo"
PROFILE = PGO / "qcsmooth.profdata"


class Unavailable(Exception):
    """A profile-guided build is not possible here (the reason is the message)."""


def llvm_major() -> str:
    try:
        out = subprocess.run(["rustc", "-vV"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise Unavailable(f"rustc -vV failed: {e}") from e
    m = re.search(r"^LLVM version: (\d+)\.", out, re.M)
    if not m:
        raise Unavailable("rustc -vV names no LLVM version")
    return m.group(1)


def profdata() -> str:
    """The llvm-profdata whose LLVM major version is rustc's (profiles are version-specific)."""
    major = llvm_major()
    for cand in (f"llvm-profdata-{major}", "llvm-profdata", f"/usr/lib/llvm-{major}/bin/llvm-profdata"):
        exe = shutil.which(cand) or (cand if Path(cand).is_file() else None)
        if not exe:
            continue
        v = subprocess.run([exe, "--version"], capture_output=True, text=True).stdout
        if re.search(rf"LLVM version {major}\.", v):
            return exe
    raise Unavailable(f"no llvm-profdata of LLVM {major}, the version rustc uses (e.g. apt-get install llvm-{major})")


def cargo(args: list[str], target: Path, rustflags: str) -> None:
    env = dict(os.environ, CARGO_TARGET_DIR=str(target), RUSTFLAGS=rustflags)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "qcsmooth-core", *args], cwd=ROOT, env=env, check=True)


def profile() -> Path:
    """Builds the instrumented training workload, runs it and merges its profile."""
    tool = profdata()
    raw = PGO / "raw"
    shutil.rmtree(raw, ignore_errors=True)
    cargo(["--example", "pgo_train"], PGO / "gen", f"-Cprofile-generate={raw}")
    subprocess.run([str(PGO / "gen" / "release" / "examples" / "pgo_train")], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    tmp = PROFILE.with_suffix(".tmp")
    subprocess.run([tool, "merge", "-o", str(tmp), str(raw)], check=True)
    os.replace(tmp, PROFILE)
    return PROFILE


def rustflags() -> str:
    """The RUSTFLAGS of a build that uses the profile."""
    return f"-Cprofile-use={PROFILE}"


def digest(folder: Path) -> str:
    """The training workload's digest of its results, from the examples in `folder`."""
    out = subprocess.run([str(folder / "pgo_train")], cwd=ROOT, capture_output=True, text=True, check=True)
    return out.stdout.split()[-1]


def examples() -> Path:
    """The core's examples built with a fresh profile, checked against the plain release
    build (built here too); returns their folder."""
    profile()
    target = PGO / "use"
    cargo(["--examples"], target, rustflags())
    folder = target / "release" / "examples"
    cargo(["--example", "pgo_train"], ROOT / "target", os.environ.get("RUSTFLAGS", ""))
    plain, guided = digest(ROOT / "target" / "release" / "examples"), digest(folder)
    if plain != guided:
        raise RuntimeError(f"pgo: the profile-guided build's results differ from the plain build's ({guided} != {plain})")
    return folder


def maturin(target: Path | None, rustflags: str) -> None:
    """Builds and installs the package into this Python's environment."""
    env = dict(os.environ, RUSTFLAGS=rustflags)
    if target is not None:
        env["CARGO_TARGET_DIR"] = str(target)
    exe = Path(sys.executable).parent / "maturin"
    subprocess.run([str(exe), "develop", "--release", "-q"], cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)


def train_package() -> str:
    """Runs the package's training workload; returns its digest."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "pgo_train.py")], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return out.stdout.split()[-1]


def package() -> Path:
    """The Python package built with a profile of its own training workload; returns the
    profile's path."""
    tool = profdata()
    plain_flags = os.environ.get("RUSTFLAGS", "")
    maturin(None, plain_flags)
    plain = train_package()
    try:
        raw = PGO / "py-raw"
        shutil.rmtree(raw, ignore_errors=True)
        maturin(PGO / "py-gen", f"-Cprofile-generate={raw}")
        train_package()
        prof = PGO / "python.profdata"
        tmp = prof.with_suffix(".tmp")
        subprocess.run([tool, "merge", "-o", str(tmp), str(raw)], check=True)
        os.replace(tmp, prof)
        maturin(PGO / "py", f"-Cprofile-use={prof}")
        guided = train_package()
        if guided != plain:
            raise RuntimeError(
                f"pgo: the profile-guided package's results differ from the plain build's ({guided} != {plain}); "
                "the plain build is installed"
            )
    except BaseException:
        # (Never leave the instrumented or a mismatching build installed.)
        maturin(None, plain_flags)
        raise
    return prof


def main(argv: list[str]) -> int:
    commands = {"profile": profile, "examples": examples, "package": package}
    if len(argv) != 1 or argv[0] not in commands:
        print("usage: python bench/pgo.py profile|examples|package", file=sys.stderr)
        return 2
    try:
        print(commands[argv[0]]())
    except Unavailable as e:
        print(f"pgo: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(e, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
