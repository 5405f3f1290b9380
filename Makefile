# knowno-drake: make install | demo | test | mutants | bench | results | records | records-scene | finetune
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# llama.cpp's native build uses AMX here and segfaults in decode: pin the ISA. Its multimodal
# library (mtmd) is left out: nothing here loads it (benchmarks/setup_time.py times the set-up).
export CMAKE_ARGS ?= -DGGML_NATIVE=OFF -DGGML_AVX2=ON -DGGML_FMA=ON -DGGML_F16C=ON -DLLAVA_BUILD=OFF

.PHONY: install demo test mutants bench results records records-scene finetune clean

install: $(STAMP)

# One stamp per set of extras, each reinstalled only when the dependencies change (pip caches
# the llama.cpp wheel it builds): the demo, records and results get the base install only, the
# suite adds the test and training extras (tests/test_finetune.py trains), the benchmarks the
# bench extra, and `make install` all of them.
EXTRAS_demo :=
EXTRAS_test := test,train
EXTRAS_bench := bench
EXTRAS_train := train
EXTRAS_all := test,bench,train
$(VENV)/.installed-%: pyproject.toml
	test -x $(PY) || { python3 -m venv $(VENV) && $(PY) -m pip install -q --upgrade pip; }
	$(PY) -m pip install -e '.$(if $(EXTRAS_$*),[$(EXTRAS_$*)])'
	touch $@

# Everything installed covers each narrower set.
$(STAMP): $(VENV)/.installed-all
	touch $(foreach x,demo test bench train,$(VENV)/.installed-$(x)) $@

demo: $(VENV)/.installed-demo
	$(VENV)/bin/knowno demo --out out/demo

# One worker per core (at most 4), a test file per worker: the files share their module
# fixtures (a loaded model, a trained adapter) and nothing else, so they run side by side.
test: $(VENV)/.installed-test
	$(PY) -m pytest -q --numprocesses auto --maxprocesses 4 --dist loadfile

# Named mutants of the judge, decide, the conformal quantile and the option parser, each
# run against its fast tests in a temporary copy; the report lists every survivor.
mutants: $(VENV)/.installed-test
	$(PY) tests/mutants.py --out docs/results/mutants.txt

bench: $(VENV)/.installed-bench
	for b in benchmarks/[!_]*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# The README's results tables, from the collected records in data/records/ (a few minutes).
results: $(VENV)/.installed-demo
	$(PY) docs/results/make_results.py

clean:
	rm -rf out build *.egg-info

# Re-collect data/records/ with the default planner (about 35 minutes of both cores here):
# calibration records at sampler seed 0, test records at seed 1 (knowno_drake/scenarios/seeds.py).
KNOWNO := $(VENV)/bin/python -m knowno_drake.cli
records: $(VENV)/.installed-demo
	for s in tabletop sorting bimanual kitchen; do \
	  $(KNOWNO) collect --setting $$s --n 400 --seed 0 --baselines none --workers 2 \
	    --out data/records/$$s-cal.jsonl --save-tasks data/records/$$s-scenarios.jsonl || exit 1; done
	for s in tabletop bimanual kitchen; do \
	  $(KNOWNO) collect --setting $$s --n 200 --seed 1 --baselines prompt,binary --workers 2 \
	    --out data/records/$$s-test.jsonl || exit 1; done
	$(KNOWNO) collect --setting sorting --n 200 --seed 1 --baselines none --workers 2 \
	  --out data/records/sorting-test.jsonl

# The scene planner's calibration records (knowno run/demo --formulation scene), on its own
# adapter: the demo settings at calibration seed 0, the default records' scenarios.
records-scene: $(VENV)/.installed-demo
	for s in tabletop bimanual kitchen; do \
	  $(KNOWNO) collect --setting $$s --n 400 --seed 0 --baselines none --workers 2 \
	    --formulation scene --out data/records/$$s-cal-scene.jsonl || exit 1; done

# Fine-tune the embedded model and install the adapter as the shipped default (about 80 minutes).
finetune: $(VENV)/.installed-train
	$(VENV)/bin/knowno finetune --out out/finetune --install
