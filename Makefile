# Set-up and entry points. `make demo` and `make test` each do all set-up on a fresh machine.
# `make test-fast` is the development tier on an installed checkout: the tests not marked `slow`
# (pure modules and light env tests, under a minute); `make test` runs everything (CI).
PY ?= python
SYSTEM_PACKAGES := libegl1 libgl1 libgles2 libegl-mesa0
export MUJOCO_GL ?= egl

.PHONY: system-deps install demo test test-fast benchmarks

system-deps:
	@if ! dpkg -s $(SYSTEM_PACKAGES) >/dev/null 2>&1; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(SYSTEM_PACKAGES); \
	fi

# The CPU build of torch is pinned first: a bare `torch` requirement would pull a multi-GB CUDA build.
install: system-deps
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[test]"

demo: install
	at-suite run ball_valve --episodes 5 --seed 0

test: install
	$(PY) -m pytest -q

test-fast:
	$(PY) -m pytest -q -m "not slow"

# The quick benchmarks (minutes; rates need an otherwise idle machine), each rewriting the record in
# benchmarks/results/ that docs/results.md cites. The long ones (success rates, the reward study) run
# one by one with the commands in docs/results.md.
benchmarks: install
	$(PY) benchmarks/env_throughput.py --json benchmarks/results/env_throughput.json
	$(PY) benchmarks/controller_equivalence.py --steps 200 > benchmarks/results/controller_equivalence.txt
	$(PY) benchmarks/controller_speed.py > benchmarks/results/controller_speed.txt
	$(PY) benchmarks/train_throughput.py > benchmarks/results/train_throughput.txt
