# knowno-drake: make install | make demo | make test | make bench | make results
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# llama.cpp's native build uses AMX here and segfaults in decode: pin the ISA.
export CMAKE_ARGS ?= -DGGML_NATIVE=OFF -DGGML_AVX2=ON -DGGML_FMA=ON -DGGML_F16C=ON

.PHONY: install demo test bench results clean

install: $(STAMP)

# Reinstall only when the dependencies change (pip caches the llama.cpp wheel it builds).
$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -e '.[test,bench,train]'
	touch $@

demo: install
	$(VENV)/bin/knowno demo --out out/demo

test: install
	$(PY) -m pytest -q

bench: install
	for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# The README's results tables, from the collected records in data/records/ (a few minutes).
results: install
	$(PY) docs/results/make_results.py

clean:
	rm -rf out build *.egg-info
