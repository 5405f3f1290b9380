#!/usr/bin/env bash
# Adds the baselines' fields to the committed records (knowno collect --update --baselines):
# one serial worker, in rounds that extend each subset (--first N keeps what a smaller
# round computed), so that whatever is done by DEADLINE holds every baseline in every
# setting. A command still running at DEADLINE is stopped; its file stays as it was.
# Run from a clean checkout: ./data/records/baselines.sh DEADLINE [SETTINGS]
#   e.g. ./data/records/baselines.sh 15:30 "tabletop bimanual kitchen"
set -u
DEADLINE=$(date -u -d "${1:?a deadline, e.g. 15:30}" +%s)
SETTINGS=${2:-tabletop bimanual kitchen sorting}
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
# One round extends each subset of every setting in SETTINGS: the test records' sentence
# baselines and Binary to N1 (sorting's also Prompt Set), the calibration records' sentence
# scores to N2 (at least 30: CP at 1-eps = 0.85, delta = 0.01 needs 29), the Ensemble Set
# to N3. Two workers may run apart on disjoint SETTINGS (they write different files).
round() {
    for s in $SETTINGS; do
        local test=binary,rawprob,perplexity
        [ "$s" = sorting ] && test=$test,prompt
        run $s test $1 $test
        run $s cal $2 rawprob,perplexity
        run $s test $3 ensemble
    done
}
round 50 30 20
round 100 30 50
round 100 30 100
round 200 30 100
round 200 30 200
