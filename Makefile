# One tooling home: `make demo` and `make test` do all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT := demo_output

.PHONY: install test lint format demo bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

test: install
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check processing tests benchmarks
	$(BIN)/ruff format --check processing tests benchmarks

format: install
	$(BIN)/ruff format processing tests benchmarks
	$(BIN)/ruff check --fix processing tests benchmarks

demo: install
	mkdir -p $(DEMO_OUT)
	$(BIN)/cartgps correct example_surveys/realistic_survey.csv --overwrite \
		--out $(DEMO_OUT)/realistic_survey.gpkg
	@echo "Open $(DEMO_OUT)/realistic_survey.gpkg in QGIS."

bench: install
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(DEMO_OUT) artifacts .pytest_cache .ruff_cache
