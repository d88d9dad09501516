# One tooling home: `make demo` and `make test` do all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT := demo_output

# Debian packages the tests use as real clients: GDAL 3.6's ogrinfo and QGIS 3.22 (the LTR
# Debian ships), run offscreen.
SYSTEM_PACKAGES := gdal-bin python3-gdal python3-qgis qgis-providers

.PHONY: install system-deps test lint format demo bench clean

system-deps:
	@missing=$$(for p in $(SYSTEM_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
		echo "installing Debian packages:" $$missing; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
			--no-install-recommends $$missing; \
	fi

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,distributed]"
	touch $(STAMP)

install: $(STAMP)

test: install system-deps
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check processing tests benchmarks
	$(BIN)/ruff format --check processing tests benchmarks

format: install
	$(BIN)/ruff format processing tests benchmarks
	$(BIN)/ruff check --fix processing tests benchmarks

demo: install
	mkdir -p $(DEMO_OUT)
	$(BIN)/cartgps correct example_surveys/realistic_survey.csv --crs EPSG:32616 \
		--antenna-height 1.2 --overwrite \
		--out $(DEMO_OUT)/realistic_survey.gpkg
	@echo "Open $(DEMO_OUT)/realistic_survey.gpkg in QGIS."

bench: install
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(DEMO_OUT) artifacts .pytest_cache .ruff_cache
