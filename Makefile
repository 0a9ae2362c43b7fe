# The two commands of the README: `make demo` and `make test`. Each prepares .venv itself.
VENV ?= .venv
PY := $(VENV)/bin/python
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: env demo test bench lint clean

env:
	@bash scripts/setup_env.sh

demo: env
	$(VENV)/bin/latent-control-demo

test: env
	timeout -k 30 3000 $(PY) -m pytest $(PYTEST_ARGS)

bench: env
	LATENT_CONTROL_EXTRAS=wheels,test,bench bash scripts/setup_env.sh
	$(PY) bench/run_all.py

clean:
	rm -rf build install log .pytest_cache
