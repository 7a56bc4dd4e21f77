#!/usr/bin/env bash
# Issue 13 target: "An ensemble of 8 seeds at ρ̄ 13 takes at most 0.6× the time of 8 serial runs
# on 2 threads". Runs the built-in scene (ρ̄ = 13, 4L × 4L, 50 steps to Γ = 0.5) as
# `mikado run --seeds 1..8` with --threads 1 and --threads 2, alternately, REPS times each, and
# prints per run the wall time, the CPU time (user + sys, of the process and its threads) and the
# 1-minute load average at start and end, then the ratio of the mean wall times (2 threads over 1)
# and of the medians. On a shared machine the load average says how far to trust the wall times:
# with other jobs on the cores, two threads cannot get two cores.
#
#   cargo build --release -p mikado-cli
#   scripts/ensemble_speedup.sh [BINARY] [REPS] [SEEDS]
#
# BINARY defaults to target/release/mikado, REPS to 3, SEEDS to 1..8 (as A..B). Output directories
# go to a temporary directory that is removed at the end.
#
# Under load from other sessions the wall ratio says little: with sched_autogroup (Linux's
# default), the CPU is shared between sessions, so a process gets its session's share whatever its
# thread count (with ~6 busy sessions on 2 cores, about a third of a core: 2 threads then run
# hardly faster than 1). So the script then runs each seed alone and prints its CPU time, and the
# makespan, in CPU seconds, of 2 threads taking the seeds from one queue in seed order (what
# `mikado run --seeds` does) over the serial sum: the ratio the ensemble reaches on 2 free cores,
# if the two threads do not slow each other down (the CPU times of the 1- and 2-thread runs above
# show whether they do).
set -euo pipefail
bin=${1:-target/release/mikado}
reps=${2:-3}
seeds=${3:-1..8}
bin=$(realpath "$bin")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
load() { cut -d' ' -f1 /proc/loadavg; }
declare -A walls
printf '%-8s %-4s %9s %9s %7s %7s\n' threads rep wall_s cpu_s load0 load1
for rep in $(seq 1 "$reps"); do
  for t in 1 2; do
    l0=$(load)
    /usr/bin/time -f '%e %U %S' -o "$work/time" \
      "$bin" run --seeds "$seeds" --threads "$t" --quiet --out "$work/t$t-$rep" >/dev/null
    read -r wall user sys <"$work/time"
    l1=$(load)
    cpu=$(echo "$user + $sys" | bc)
    printf '%-8s %-4s %9s %9s %7s %7s\n' "$t" "$rep" "$wall" "$cpu" "$l0" "$l1"
    walls[$t]="${walls[$t]:-} $wall"
    rm -rf "$work/t$t-$rep"
  done
done
python3 - "${walls[1]}" "${walls[2]}" <<'PY'
import sys, statistics as st
one = [float(x) for x in sys.argv[1].split()]
two = [float(x) for x in sys.argv[2].split()]
print(f"mean wall: 1 thread {st.mean(one):.2f} s, 2 threads {st.mean(two):.2f} s, "
      f"ratio {st.mean(two)/st.mean(one):.3f}; median ratio {st.median(two)/st.median(one):.3f}; "
      f"best ratio {min(two)/min(one):.3f}")
PY

first=${seeds%..*}
last=${seeds#*..}
cpus=""
for s in $(seq "$first" "$last"); do
  /usr/bin/time -f '%U %S' -o "$work/time" "$bin" run --seed "$s" --quiet --out "$work/s$s" >/dev/null
  read -r user sys <"$work/time"
  cpus="$cpus $(echo "$user + $sys" | bc)"
  rm -rf "$work/s$s"
done
python3 - "$cpus" <<'PY'
import sys
c = [float(x) for x in sys.argv[1].split()]
def queue(times, threads=2):
    free = [0.0] * threads
    for t in times:
        i = free.index(min(free))
        free[i] += t
    return max(free)
total = sum(c)
print("per-seed CPU s:", " ".join(f"{x:.2f}" for x in c), f"(sum {total:.2f}, max {max(c):.2f})")
print(f"2-thread makespan / serial, CPU time: queue in seed order {queue(c)/total:.3f}, "
      f"longest first {queue(sorted(c, reverse=True))/total:.3f}, bound {max(total/2, max(c))/total:.3f}")
PY
