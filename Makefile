# Go-Zone: the two commands a new machine needs are `make demo` and `make test`;
# both run the set-up first (SWI-Prolog >= 9.1.12, .venv with the project in editable mode).
PY := .venv/bin/python

.PHONY: setup demo test bench clean

setup:
	@bash scripts/setup.sh

demo: setup
	@bash scripts/demo.sh

test: setup
	@$(PY) -m pytest

bench: setup
	$(PY) bench/reasoning.py
	$(PY) bench/petri.py
	$(PY) bench/world.py
	$(PY) bench/runtime.py
	$(PY) bench/campaign.py
	$(PY) bench/discover.py
	$(PY) bench/gridding.py

clean:
	rm -rf out .pytest_cache .hypothesis
