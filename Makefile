# One tooling home: `make demo` and `make test` do all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT := demo_output

# Debian packages the tests use as real clients: GDAL 3.6's ogrinfo and QGIS 3.22 (the LTR
# Debian ships), run offscreen; Chromium for the Workbench's real-browser test (Playwright).
SYSTEM_PACKAGES := gdal-bin python3-gdal python3-qgis qgis-providers chromium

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
	$(BIN)/python -m pip install -q -e ".[test,distributed,widgets]"
	# the notebooks' kernel, inside the venv (no global state); papermill asks for it by name
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

install: $(STAMP)

test: install system-deps lint
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check _cartgps_cli.py processing cartgps_widgets tests benchmarks example_surveys
	$(BIN)/ruff format --check _cartgps_cli.py processing cartgps_widgets tests benchmarks example_surveys

format: install
	$(BIN)/ruff format _cartgps_cli.py processing cartgps_widgets tests benchmarks
	$(BIN)/ruff check --fix _cartgps_cli.py processing cartgps_widgets tests benchmarks

demo: install
	rm -rf $(DEMO_OUT)
	TQDM_DISABLE=1 $(BIN)/cartgps report example_surveys/realistic_survey.csv --out $(DEMO_OUT) \
		--crs EPSG:32616 --antenna-height 1.2 --emi-channel EM61 --emi-height 0.4 \
		--mag-channel MAG --mag-height 0.3 --field-inclination 65 --field-declination 2
	@echo "The report is $(DEMO_OUT)/survey_report.html; open $(DEMO_OUT)/*.gpkg in QGIS."

bench: install
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(DEMO_OUT) artifacts .pytest_cache .ruff_cache
