#!/usr/bin/env bash
# Simulates the execution data of a physics setting again from a clean checkout, into fresh
# caches: the calibration records' `executes` (every acceptable option of every step), then
# the test runs of the methods whose actions need only the scores (make results simulates
# the baselines' few others). Run one setting per process: ./data/records/resim.sh tabletop
# (EXECUTOR=process WORKERS=2 runs each step in two worker processes; default serial).
set -eu
s=${1:?a setting: tabletop or bimanual}
PY=${PYTHON:-python}
EX="--executor ${EXECUTOR:-serial} ${WORKERS:+--workers $WORKERS}"
R=data/records
rm -f $R/$s-cal.executions.jsonl $R/$s-test.executions.jsonl
t0=$(date -u +%s)
$PY -m knowno_drake.cli collect --setting $s --tasks $R/$s-scenarios.jsonl --update $R/$s-cal.jsonl \
    --cache $R/$s-cal.executions.jsonl --execute $EX 2>&1 | grep -v -e '^llama' -e '━' | tail -2
echo "$(date -u +%H:%M:%S) $s-cal: $(( $(date -u +%s) - t0 )) s"
t0=$(date -u +%s)
$PY -m knowno_drake.cli evaluate --setting $s --records $R/$s-cal.jsonl --test-records $R/$s-test.jsonl \
    --tasks $R/$s-test-scenarios.jsonl --cache $R/$s-test.executions.jsonl --epsilon 0.15 --delta 0.01 \
    --truth plan --methods knowno,simple,prompt,nohelp,risk $EX --seed 0 \
    --out "${TMPDIR:-/tmp}/resim-$s" 2>&1 | grep -v -e '^llama' -e '━' | tail -2
echo "$(date -u +%H:%M:%S) $s-test: $(( $(date -u +%s) - t0 )) s"
