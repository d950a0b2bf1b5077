# hsehv: the two commands a new user needs are `make demo` and `make test`; both set up first.
# `make check` is the quick loop while editing (library tests, no ROS graph); `make lint` runs ruff.
SHELL := /bin/bash
.PHONY: setup demo test check lint docs bench reproduce clean

setup:
	@bash scripts/setup.sh

demo: setup
	@bash scripts/demo.sh

# every core (at most 4: one ROS domain per worker, tests/conftest.py); a test file stays on one worker
PARALLEL := -n auto --maxprocesses 4 --dist loadfile

test: setup
	@. scripts/env.sh && ruff check . && ruff format --check .
	@bash scripts/test.sh -q $(PARALLEL)

check: setup
	@bash scripts/test.sh -q $(PARALLEL) -m 'not ros and not slow'

lint:
	@. scripts/env.sh && ruff check . && ruff format --check .

docs:
	@. scripts/env.sh && python scripts/gen_interfaces.py \
	  && PYTHONPATH="src/hsehv_sim:$${PYTHONPATH:-}" python -m hsehv_sim reproduce -o docs/reproduction.md

bench: setup
	@. scripts/env.sh && python bench/sim.py --quick && python bench/analyse.py --quick && python bench/opt.py --quick && python bench/control.py --quick

reproduce: setup
	@. scripts/env.sh && python -m hsehv_sim reproduce -o docs/reproduction.md

clean:
	rm -rf build install log out
