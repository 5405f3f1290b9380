#!/usr/bin/env bash
# Adds the baselines' fields to the committed records (knowno collect --update --baselines):
# one serial worker, in rounds that extend each subset (--first N keeps what a smaller
# round computed), so that whatever is done by DEADLINE holds every baseline in every
# setting. A command still running at DEADLINE is stopped; its file stays as it was.
# Run from a clean checkout: ./data/records/baselines.sh [DEADLINE, e.g. 11:47]
set -u
DEADLINE=$(date -u -d "${1:-11:47}" +%s)
PY=${PYTHON:-python}
R=data/records
run() {  # setting, records kind (test/cal), N, baselines
    local s=$1 kind=$2 n=$3 b=$4 left=$(( DEADLINE - $(date -u +%s) ))
    local tasks=$R/$s-scenarios.jsonl
    [ "$kind" = test ] && tasks=$R/$s-test-scenarios.jsonl
    if [ $left -lt 120 ]; then echo "skip $s-$kind --first $n $b (deadline)"; return; fi
    local t0=$(date -u +%s)
    timeout $left $PY -m knowno_drake.cli collect --setting $s --tasks $tasks \
        --update $R/$s-$kind.jsonl --baselines $b --first $n --executor serial 2>&1 \
        | grep -v -e '^llama' -e '━' | tail -1
    echo "$(date -u +%H:%M:%S) $s-$kind --first $n $b: $(( $(date -u +%s) - t0 )) s (exit ${PIPESTATUS[0]})"
}
# round: single-step N (test sentence baselines + Binary, cal sentence scores, Ensemble),
# then sorting's (three decisions a record; it also gets Prompt Set). The calibration
# subsets are at least 30 records: CP at 1-eps = 0.85, delta = 0.01 needs 29.
round() {
    for s in tabletop bimanual kitchen; do
        run $s test $1 binary,rawprob,perplexity
        run $s cal $2 rawprob,perplexity
        run $s test $3 ensemble
    done
    run sorting test $4 binary,rawprob,perplexity,prompt
    run sorting cal $5 rawprob,perplexity
    run sorting test $6 ensemble
}
round 25 30 10 10 30 5
round 50 30 20 20 30 10
round 100 60 40 40 60 20
round 200 100 100 100 100 50
