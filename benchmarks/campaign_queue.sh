#!/usr/bin/env bash
# A queue of declared campaigns, one after another, each from the same source tree and resumable:
# rerunning the queue skips finished runs and resumes the others from their checkpoints, so an
# interrupted queue loses only what its running runs did since their last checkpoint (OUT_ROOT
# itself must survive: a machine that is shut down takes it along).
#
#   benchmarks/campaign_queue.sh SRC OUT_ROOT NAME:DIR[:PROFILE] [NAME:DIR[:PROFILE] ...]
#
# SRC is a checkout (usually a `git worktree` at the commit that declared the campaigns) whose
# devlearn package runs them (PYTHONPATH=SRC); NAME is a campaign file benchmarks/NAME.toml of SRC,
# DIR its directory under OUT_ROOT, PROFILE the file's profile (`--profile`; without it, the
# campaign command's default, `paper`). Each campaign runs niced, without a progress bar (a log line
# per finished run). A campaign that exits non-zero (a failed run, say) does not stop the queue:
# the next one starts, and the queue exits with that status at its end. DEVLEARN (default:
# `devlearn` on PATH) names the command, PARALLEL_RUNS (default 2) the runs at a time. In the
# background:
#
#   nohup benchmarks/campaign_queue.sh /work/campaigns/src /work/campaigns/out \
#       order_power:order-power compare_optimizers_linear:cmp-lin >> /work/campaigns/driver.log 2>&1 &
set -u
if [ "$#" -lt 3 ]; then
  echo "usage: $0 SRC OUT_ROOT NAME:DIR[:PROFILE] [NAME:DIR[:PROFILE] ...]" >&2
  exit 2
fi
src=$(cd "$1" && pwd) || { echo "$0: no source tree at $1" >&2; exit 2; }
out=$2
shift 2
split() {  # NAME:DIR[:PROFILE] -> name, dir, profile ("-" when not given)
  name=${1%%:*} rest=${1#*:}
  dir=${rest%%:*} profile=-
  [ "$dir" = "$rest" ] || profile=${rest#*:}
}
for pair in "$@"; do
  split "$pair"
  if [ "$name" = "$pair" ] || [ -z "$dir" ] || [ -z "$profile" ] || [ ! -f "$src/benchmarks/$name.toml" ]; then
    echo "$0: $pair: give NAME:DIR or NAME:DIR:PROFILE, with benchmarks/NAME.toml in $src" >&2
    exit 2
  fi
done
mkdir -p "$out"
for pair in "$@"; do
  split "$pair"
  chosen=()
  [ "$profile" = - ] || chosen=(--profile "$profile")
  echo "$(date -u +%FT%TZ) start $name${chosen[1]:+ (profile ${chosen[1]})} from $(git -C "$src" rev-parse --short HEAD 2>/dev/null || echo "$src") into $out/$dir"
  (cd "$src" && PYTHONPATH="$src" MUJOCO_GL="${MUJOCO_GL:-egl}" nice -n 10 "${DEVLEARN:-devlearn}" campaign \
      "benchmarks/$name.toml" ${chosen[@]+"${chosen[@]}"} --out "$out/$dir" --parallel-runs "${PARALLEL_RUNS:-2}" --no-progress)
  rc=$?
  echo "$(date -u +%FT%TZ) end $name rc=$rc"
  [ "$rc" -eq 0 ] || worst=$rc
done
exit "${worst:-0}"
