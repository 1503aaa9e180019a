#!/usr/bin/env bash
# Run by .ci/run after the README's test command (in its venv, which has build and twine from the test extra); can be
# run alone: bash .ci/wheel_check.sh. The wheel, tested:
# 1. python -m build makes the sdist and, from it, the wheel; twine check --strict accepts both;
# 2. the wheel holds every module of sb3_decairl/, py.typed and the shipped zoo configs (sb3_decairl/zoo_configs/),
#    equal to the source's, and nothing else but its dist-info; the sdist holds py.typed and the configs too;
# 3. the wheel (not editable, with the zoo extra) goes into a fresh venv, and from a folder outside the clone (so the
#    source tree cannot be imported) it runs the quickstart at a small budget, the command line's record / train /
#    evaluate and one zoo train with a shipped config by name (--conf-file dec_airl). Small budgets: about 2
#    minutes on 2 cores (125 s on a loaded machine), most of it the venv's install.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
# the throwaway venv (about 2 GB: torch, pybullet, the zoo's extra) lives in memory where there is room: on this
# machine's disk, deleting it took 2 minutes, more than installing it
base=/tmp
if [ -d /dev/shm ] && [ -w /dev/shm ] && [ "$(df -Pk /dev/shm | awk 'NR == 2 {print $4}')" -gt 6000000 ]; then
    base=/dev/shm
fi
work=$(mktemp -d -p "$base")
trap 'rm -rf "$work"' EXIT
SECONDS=0

# built from a copy of the files git knows (tracked, and untracked but not ignored): an earlier build's or editable
# install's sb3_decairl.egg-info/SOURCES.txt in the clone would otherwise put files in the sdist that the
# configuration leaves out, and hide that
src="$work/src"
mkdir "$src"
git -C "$repo" ls-files -z --cached --others --exclude-standard \
    | tar -C "$repo" --null -T - --ignore-failed-read -cf - 2>/dev/null | tar -C "$src" -xf -
python -m build --outdir "$work/dist" "$src" >"$work/build.log" 2>&1 || { tail -n 40 "$work/build.log"; exit 1; }
python -m twine check --strict "$work"/dist/*
wheel=$(ls "$work"/dist/*.whl)
python - "$src" "$wheel" "$work"/dist/*.tar.gz <<'EOF'
import pathlib
import sys
import tarfile
import zipfile

src, wheel, sdist = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3]
names = set(zipfile.ZipFile(wheel).namelist())
package = src / "sb3_decairl"
modules = {p.relative_to(src).as_posix() for p in package.rglob("*.py") if "__pycache__" not in p.parts}
configs = {p.relative_to(src).as_posix() for p in (package / "zoo_configs").glob("*.yml")}
assert configs, "no zoo configs under sb3_decairl/zoo_configs/"
expected = modules | configs | {"sb3_decairl/py.typed"}
missing = sorted(expected - names)
assert not missing, f"the wheel lacks {missing}"
dist_info = {n for n in names if n.split("/")[0].endswith(".dist-info")}
extra = sorted(names - expected - dist_info)
assert not extra, f"the wheel holds files that are not the package's: {extra}"
with zipfile.ZipFile(wheel) as z:
    differ = [c for c in sorted(configs) if z.read(c) != (src / c).read_bytes()]
    entry_points = z.read(next(n for n in dist_info if n.endswith("/entry_points.txt"))).decode()
    metadata = z.read(next(n for n in dist_info if n.endswith("/METADATA"))).decode()
assert not differ, f"the wheel's {differ} differ from the source's"
assert "sb3-decairl = sb3_decairl.cli:main" in entry_points, entry_points
assert "Provides-Extra: zoo" in metadata
in_sdist = {n.split("/", 1)[1] for n in tarfile.open(sdist).getnames() if "/" in n}
assert {"sb3_decairl/py.typed", *configs} <= in_sdist, sorted({"sb3_decairl/py.typed", *configs} - in_sdist)
print(f"wheel_check: {pathlib.Path(wheel).name}: {len(modules)} modules, py.typed, {len(configs)} zoo configs "
      f"({', '.join(sorted(pathlib.Path(c).stem for c in configs))}), {len(dist_info)} dist-info files")
EOF
echo "wheel_check: built and checked after ${SECONDS}s"

python3 -m venv "$work/venv"
. "$work/venv/bin/activate"
unset PYTHONPATH
pip install -q torch==2.13.0
pip install -q "$wheel[zoo]"
echo "wheel_check: wheel installed in a fresh venv after ${SECONDS}s"

mkdir "$work/run"
cd "$work/run"
export OMP_NUM_THREADS=1 SB3_DECAIRL_REPO="$repo"
test "$(command -v sb3-decairl)" = "$work/venv/bin/sb3-decairl"
python - <<'EOF'
import importlib.metadata
import json
import os
import pathlib
import sys

import sb3_decairl
from sb3_decairl.zoo import config_path

repo = pathlib.Path(os.environ["SB3_DECAIRL_REPO"]).resolve()
for path in (pathlib.Path(sb3_decairl.__file__), config_path("dec_airl")):
    path = path.resolve()
    assert repo not in path.parents and pathlib.Path(sys.prefix).resolve() in path.parents, f"{path} is not the venv's"
direct_url = importlib.metadata.distribution("sb3-decairl").read_text("direct_url.json")
assert direct_url is None or not json.loads(direct_url).get("dir_info", {}).get("editable"), direct_url
print(f"wheel_check: sb3_decairl {sb3_decairl.__version__} from {pathlib.Path(sb3_decairl.__file__).parent}")
EOF

sb3-decairl quickstart --pairs 600 --timesteps 2048 --n-envs 4 --episodes 4 --no-progress
test -s quickstart_output/quickstart.json
sb3-decairl record --pairs 500 --output onion_demos.npz
sb3-decairl train onion_demos.npz --timesteps 2048 --n-envs 4 --no-progress --output dec_airl_onion.zip
sb3-decairl evaluate dec_airl_onion.zip --demos onion_demos.npz --episodes 4 --json evaluation.json
test -s evaluation.json
# the config's onion entry names onion_demos.npz, in the working folder
python -m sb3_decairl.zoo train --algo dec_airl --env sb3_decairl/OnionSorting-v0 --conf-file dec_airl -n 2048 \
    --num-threads 1 --eval-freq -1 -f logs --seed 0 \
    -params n_envs:2 n_steps:64 batch_size:64 n_epochs:1 demo_batch_size:64 >zoo_train.log 2>&1 \
    || { tail -n 40 zoo_train.log; exit 1; }
grep "Loading hyperparameters from: .*/site-packages/sb3_decairl/zoo_configs/dec_airl.yml" zoo_train.log  # the shipped file
python -c "
import glob
from sb3_decairl import DecAIRL
saved = glob.glob('logs/dec_airl/*/*.zip')
assert saved, 'the zoo saved no model'
assert DecAIRL.load(saved[0]).num_timesteps >= 2048"
echo "wheel_check: the quickstart, record / train / evaluate and the zoo train ran from the wheel after ${SECONDS}s"
cd /
rm -rf "$work"
trap - EXIT
echo "wheel_check: passed, took ${SECONDS}s"
