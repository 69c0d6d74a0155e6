#!/usr/bin/env bash
# GPU runs for the FT-Net environment and heuristic issues. Run from the repository root on the GPU machine after
# `source .devpack/device.sh env` (docs/gpu.md). Two phases, one device call each (a call may last 10 minutes):
#   bash docs/gpu_go1_ft.sh bench go1_ft     # env throughput table, then train go1_ft
#   bash docs/gpu_go1_ft.sh go1_ft_noheur    # train the baseline without heuristics (same seed and budget)
#   bash docs/gpu_go1_ft.sh eval             # Table II (+ Fig. 8) over the variants trained on this machine
# Each training: 4096 worlds, $ITERS iterations, seed 1; then play 20 s at 0.35 m/s with FR_calf alpha = 0 at 10 s.
set -euo pipefail
OUT=${OUT:-out}; mkdir -p "$OUT"
ITERS=${ITERS:-300}
RUNS=${RUNS:-/root/runs}
for job in "$@"; do
  if [ "$job" = eval ]; then  # Table II / heuristic benchmark over every variant trained above on this machine
    variants=""
    for t in go1_ft go1_ft_noheur go1_ft_gcpo go1_ft_acdr go1_ft_drparam go1_ft_netparam go1_ft_encnetparam; do
      ls -d "$RUNS/$t"/*_gpu >/dev/null 2>&1 && variants="$variants --variant $t=$t"
    done
    python3 -m ftnet.eval $variants --logdir "$RUNS" --out "$OUT/table2" --terrains slope cobble steps \
      > "$OUT/eval.log" 2>&1 || { tail -40 "$OUT/eval.log"; exit 1; }
    cat "$OUT/table2.md"
    continue
  fi
  if [ "$job" = bench ]; then
    python3 -m ftnet.bench --tasks go1_flat go1_ft --num_envs ${BENCH_ENVS:-1024 4096 8192} --steps 100 --json "$OUT/bench_env.json" \
      > "$OUT/bench.log" 2>&1 || { tail -40 "$OUT/bench.log"; exit 1; }
    grep -E "^(task|go1_)" "$OUT/bench.log"
    continue
  fi
  python3 train.py --task "$job" --num_envs "${NUM_ENVS:-4096}" --max_iterations "$ITERS" --seed 1 --logdir "$RUNS" \
    --run_name gpu > "$OUT/train_$job.log" 2>&1 || { tail -40 "$OUT/train_$job.log"; exit 1; }
  grep -E "^\[ftnet\]" "$OUT/train_$job.log"
  run=$(ls -d "$RUNS/$job"/*_gpu | tail -1)
  python3 play.py --task "$job" --load_run "$run" --cmd 0.35,0,0 --steps 1000 --fault FR_calf=0.0@10 \
    --json "$OUT/play_$job.json" 2>&1 | grep "ftnet\] play"
  python3 scripts/collect_result.py "$run" "$OUT/play_$job.json" "$OUT/$job.json" > /dev/null
  python3 - "$OUT/$job.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
keep = {k: round(v, 4) for k, v in d["final_20_iterations"].items() if "Monitor" in k or "Train/" in k}
print("final 20 iterations:", json.dumps(keep))
PY
  [ "$job" = go1_ft ] && cp "$run/model_$((ITERS - 1)).pt" "$OUT/${job}_model.pt"
  gzip -f "$OUT/train_$job.log"
done
# at most 8 files come back from a device call: the logs travel as one archive
logs=$(cd "$OUT" && ls bench.log eval.log train_*.log.gz 2>/dev/null || true)
[ -n "$logs" ] && (cd "$OUT" && tar -cf logs.tar $logs && rm -f $logs)
