"""The compaction comparison's finished runs, kept in the repository so that its 20-seed sweep
can span sessions on machines that start empty.

``pack`` writes one archive per seed whose 18 function items are all done
(``docs/compaction/sweep/seedNN.tar.xz``, about 0.2 MB: the items are JSON with every kind's
curves) and one of the arm items (``arm.tar.xz``); an archive that exists is left as it is (a
seed's runs never change: they are deterministic in their seed). ``unpack`` puts every archived
item back into the comparison's output folder, never over a file that is there, after which the
comparison's command resumes where the archives end:

    python scripts/sweep_archive.py unpack results/compaction
    xcsf-experiments compaction --compaction ... --runs 20 --arm-runs 3 --eval-every 1000 \\
        --runs-out results/figure2/runs --out results/compaction
    python scripts/sweep_archive.py pack results/compaction
"""
from __future__ import annotations

import argparse
import re
import sys
import tarfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from xcsf._files import atomic_write

ARCHIVES = Path(__file__).resolve().parents[1] / "docs" / "compaction" / "sweep"
#: Figure 2's configurations: 3 functions x m in 1..3 x a in 1, 2
ITEMS_PER_SEED = 18
_SEED = re.compile(r"_s(\d+)_[0-9a-f]{10}-[0-9a-f]{10}\.json$")


def _by_seed(folder: Path) -> dict:
    seeds = {}
    for path in sorted(folder.glob("*.json")):
        m = _SEED.search(path.name)
        if m:
            seeds.setdefault(int(m.group(1)), []).append(path)
    return seeds


def _write(archive: Path, files, arcdir: str) -> None:
    """The archive, written beside its place and renamed over it: never half written."""
    def write(fh):
        with tarfile.open(fileobj=fh, mode="w:xz") as tar:
            for f in files:
                tar.add(f, arcname=f"{arcdir}/{f.name}")
    archive.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(archive, write)


def pack(out_dir, archives=ARCHIVES) -> list:
    """Archives every complete seed of ``out_dir/functions`` and the arm items; returns the new archives."""
    out_dir, archives = Path(out_dir), Path(archives)
    written = []
    for seed, files in sorted(_by_seed(out_dir / "functions").items()):
        target = archives / f"seed{seed:02d}.tar.xz"
        if len(files) == ITEMS_PER_SEED and not target.exists():
            _write(target, files, "functions")
            written.append(target)
    arm = sorted((out_dir / "arm").glob("*.json"))
    target = archives / "arm.tar.xz"
    if arm and not target.exists():
        _write(target, arm, "arm")
        written.append(target)
    return written


def unpack(out_dir, archives=ARCHIVES) -> int:
    """Extracts every archive's items into ``out_dir`` that are not there; returns how many."""
    out_dir, archives = Path(out_dir), Path(archives)
    added = 0
    for archive in sorted(archives.glob("*.tar.xz")):
        with tarfile.open(archive, mode="r:xz") as tar:
            for member in tar.getmembers():
                parts = Path(member.name).parts
                if not member.isfile() or len(parts) != 2 or parts[0] not in ("functions", "arm"):
                    raise ValueError(f"{archive}: unexpected member {member.name!r}")
                target = out_dir / member.name
                if target.exists():
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                data = tar.extractfile(member).read()
                atomic_write(target, lambda fh: fh.write(data))
                added += 1
    return added


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("action", choices=("pack", "unpack"))
    p.add_argument("out_dir", help="the comparison's --out folder")
    p.add_argument("--archives", default=str(ARCHIVES), help="folder of the archives (default %(default)s)")
    a = p.parse_args(argv)
    if a.action == "pack":
        for path in pack(a.out_dir, a.archives):
            print(f"wrote {path}")
    else:
        print(f"{unpack(a.out_dir, a.archives)} items added to {a.out_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
