# hsehv: the two commands a new user needs are `make demo` and `make test`; both set up first.
# `make check` is the quick loop while editing (library tests, no ROS graph); `make lint` runs ruff.
SHELL := /bin/bash
.PHONY: setup demo test check lint docs bench reproduce clean

setup:
	@bash scripts/setup.sh

demo: setup
	@bash scripts/demo.sh

test: setup
	@. scripts/env.sh && ruff check . && ruff format --check .
	@bash scripts/test.sh -q

check: setup
	@bash scripts/test.sh -q -m 'not ros and not slow'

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
