# The two README commands: `make demo` (a handover on a generated bag, with a summary) and
# `make test`. Both run the idempotent set-up first; `make setup` alone also works.
.PHONY: setup demo test clean

setup:
	@bash scripts/setup.sh

demo: setup
	@bash -c 'source build/env.sh && rosrun handover demo'

test: setup
	@bash scripts/test.sh

clean:
	rm -rf build
