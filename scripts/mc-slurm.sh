#!/usr/bin/env bash
# Runs a tether-mc campaign on a Slurm cluster: one job array of N tasks, task i running
# `tether-mc run CAMPAIGN --shard i/N` (from SLURM_ARRAY_TASK_ID), and a merge job that starts
# only when every task succeeded (--dependency=afterok) and writes the campaign's summary.
#
#   scripts/mc-slurm.sh CAMPAIGN.toml --shards N [--partition P] [--out DIR] [--runs R]
#                       [--threads T] [--time HH:MM:SS] [--tether-mc PATH]
#
# DIR (default ./mc-<campaign name>) must be on a file system every node sees; so must the
# campaign file and tether-mc (default: tether-mc on PATH, else build/mc/tether-mc here).
# Prints the two job ids and where the summary will be; the merged summary is
# DIR/merged/summary.json (and junit.xml); each task's log DIR/slurm-<job>_<task>.out.
# The merge job exits 4 when a pass criterion fails (tether-mc's exit status).
set -euo pipefail
die() { echo "mc-slurm.sh: error: $*" >&2; exit 2; }

campaign="" shards="" partition="" out="" runs="" threads="" time_limit="" mc=""
while (($#)); do
  case $1 in
    --shards) shards=${2:-}; shift 2 || die "--shards needs a value" ;;
    --partition) partition=${2:-}; shift 2 || die "--partition needs a value" ;;
    --out) out=${2:-}; shift 2 || die "--out needs a value" ;;
    --runs) runs=${2:-}; shift 2 || die "--runs needs a value" ;;
    --threads) threads=${2:-}; shift 2 || die "--threads needs a value" ;;
    --time) time_limit=${2:-}; shift 2 || die "--time needs a value" ;;
    --tether-mc) mc=${2:-}; shift 2 || die "--tether-mc needs a value" ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option $1" ;;
    *) [[ -z $campaign ]] || die "one campaign file only ($1)"; campaign=$1; shift ;;
  esac
done
[[ -n $campaign ]] || die "no campaign file (usage: mc-slurm.sh CAMPAIGN.toml --shards N)"
[[ -f $campaign && -r $campaign ]] || die "$campaign: not a readable file"
[[ $shards =~ ^[1-9][0-9]{0,4}$ ]] || die "--shards must be a whole number in [1, 99999] (got '${shards}')"
[[ -z $runs || $runs =~ ^[1-9][0-9]{0,8}$ ]] || die "--runs must be a whole number >= 1"
[[ -z $threads || $threads =~ ^[1-9][0-9]{0,3}$ ]] || die "--threads must be a whole number >= 1"
command -v sbatch >/dev/null || die "sbatch not found (Slurm client; scripts/setup.sh installs slurm-wlm)"
if [[ -z $mc ]]; then
  mc=$(command -v tether-mc || true)
  [[ -n $mc ]] || mc="$(cd "$(dirname "$0")/.." && pwd)/build/mc/tether-mc"
fi
[[ -x $mc ]] || die "$mc: tether-mc not found or not executable (--tether-mc PATH)"
mc=$(realpath "$mc")
campaign=$(realpath "$campaign")
# The campaign is checked here, once, so a typo fails now and not in N queued tasks.
check=$(mktemp -d)
rc=0
"$mc" run "$campaign" --only 0 --quiet --out "$check/out" >/dev/null 2>"$check/err" || rc=$?
if ((rc == 2)); then cat "$check/err" >&2; rm -rf "$check"; exit 2; fi
rm -rf "$check"
if [[ -z $out ]]; then
  name=$(basename "$campaign" .toml)
  out="$PWD/mc-$name"
fi
mkdir -p "$out"
out=$(realpath "$out")

opts=(--parsable -J tether-mc)
[[ -n $partition ]] && opts+=(--partition "$partition")
[[ -n $time_limit ]] && opts+=(--time "$time_limit")
extra=""
[[ -n $runs ]] && extra+=" --runs $runs"
[[ -n $threads ]] && extra+=" --threads $threads" && opts+=(--cpus-per-task "$threads")
q() { printf '%q' "$1"; }
array_id=$(sbatch "${opts[@]}" --array="0-$((shards - 1))" -o "$out/slurm-%A_%a.out" \
  --wrap "exec $(q "$mc") run $(q "$campaign") --shard \${SLURM_ARRAY_TASK_ID}/$shards$extra --quiet --out $(q "$out")/shard-\${SLURM_ARRAY_TASK_ID}")
array_id=${array_id%%;*}
dirs=""
for ((i = 0; i < shards; ++i)); do dirs+=" $(q "$out/shard-$i")"; done
merge_id=$(sbatch "${opts[@]}" --dependency="afterok:$array_id" -o "$out/merge-%j.out" \
  --wrap "exec $(q "$mc") merge$dirs --out $(q "$out")/merged")
merge_id=${merge_id%%;*}
echo "array job $array_id ($shards tasks), merge job $merge_id (afterok:$array_id)"
echo "summary: $out/merged/summary.json (JUnit: $out/merged/junit.xml)"
