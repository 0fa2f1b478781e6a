# ehbench: the two commands a new user needs are `make report` and `make test`.
PY := .venv/bin/python
VENV_STAMP := .venv/.installed
SPEC ?= experiments/robustness.yaml
RESULTS ?= results/robustness.h5
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache

.PHONY: install test bench report nightly calibration claims-map tune lint clean

$(VENV_STAMP): pyproject.toml
	python3 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev,dask,sensitivity,frame]'
	touch $(VENV_STAMP)

install: $(VENV_STAMP)

test: $(VENV_STAMP)
	$(PY) -m pytest -q

bench: $(VENV_STAMP)
	$(PY) benchmarks/run.py

report: $(VENV_STAMP)
	.venv/bin/ehbench run $(SPEC) -o $(RESULTS)
	.venv/bin/ehbench onset $(SPEC) -o $(RESULTS)
	.venv/bin/ehbench report $(RESULTS) -o reports/robustness/

# The nightly regression (docs/regression.md): the robustness study afresh, regressed against
# its committed baseline; the history line and the trend figure are written even when the
# regression fails; the onset gain (docs/onset.md) is searched afresh into the nightly file.
# Exit status: the first failure of run, onset, regress (1 regression, 2 error), report.
NIGHTLY_RESULTS ?= results/nightly.h5
NIGHTLY_REPORT ?= reports/nightly
NIGHTLY_BASELINE ?= baselines/robustness.json
HISTORY ?= results/history.jsonl
nightly: $(VENV_STAMP)
	@mkdir -p $(NIGHTLY_REPORT); rc=0; \
	.venv/bin/ehbench run experiments/robustness.yaml -o $(NIGHTLY_RESULTS) --force || rc=$$?; \
	.venv/bin/ehbench onset experiments/robustness.yaml -o $(NIGHTLY_RESULTS) --force \
	  || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
	.venv/bin/ehbench regress $(NIGHTLY_RESULTS) --baseline $(NIGHTLY_BASELINE) --md \
	  --history $(HISTORY) --trend $(NIGHTLY_REPORT)/trend.png > $(NIGHTLY_REPORT)/regression.md \
	  || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
	cat $(NIGHTLY_REPORT)/regression.md; \
	.venv/bin/ehbench report $(NIGHTLY_RESULTS) -o $(NIGHTLY_REPORT)/ --history $(HISTORY) \
	  || { r=$$?; [ $$rc -ne 0 ] || rc=$$r; }; \
	echo "make nightly: exit $$rc (regress: 0 pass, 1 regression, 2 error)"; exit $$rc

# The calibration study (docs/calibration.md): the claims of CLAIMS.md across rig variants
# around the calibrated paper preset. experiments/calibration.yaml is generated (and
# refreshed here) by experiments/make_calibration.py; resumable like make report.
calibration: $(VENV_STAMP)
	$(PY) experiments/make_calibration.py
	.venv/bin/ehbench run experiments/calibration.yaml -o results/calibration.h5
	.venv/bin/ehbench report results/calibration.h5 -o reports/calibration/

# The claims map (docs/claims-map.md): the claims over the plausible rigs, one rig parameter
# at a time and on a small grid; experiments/claims_map.yaml is generated (and refreshed
# here) by experiments/make_claims_map.py; the onset gain is searched per claim set; the
# report draws the claims-by-parameter matrices and no trace figure (MAP_REPORT_FLAGS= to
# draw them). Resumable like make report.
MAP_REPORT_FLAGS ?= --no-figures
claims-map: $(VENV_STAMP)
	$(PY) experiments/make_claims_map.py
	.venv/bin/ehbench run experiments/claims_map.yaml -o results/claims_map.h5
	.venv/bin/ehbench onset experiments/claims_map.yaml -o results/claims_map.h5
	.venv/bin/ehbench report results/claims_map.h5 -o reports/claims_map/ $(MAP_REPORT_FLAGS)

# Re-tune the PID by every rule (SIMC, Tyreus-Luyben, min-ITAE) on experiments/comparison.yaml
# and write the records (experiments/tuning/), the PIDParams defaults (SIMC) and the
# pid_rules groups of experiments/robustness.yaml (docs/controllers.md, "Tuning rules").
# Run after a change of the rig preset; tests/test_tune.py says when it is due.
tune: $(VENV_STAMP)
	$(PY) experiments/make_tuning.py

lint: $(VENV_STAMP)
	.venv/bin/ruff check ehbench tests benchmarks
	.venv/bin/ruff format --check ehbench tests benchmarks

clean:
	rm -rf .venv .numba_cache results reports
