# QD-MAPPER: build, run the quick experiment through the HTTP service, test, benchmark.
PYTHON ?= python3
PORT ?= 8765
DATA ?= qdmapper-data
BUILD := solvers/build
STAMP := $(BUILD)/.python-installed

# Runs a set-up step with its output in $(BUILD)/$(2).log; on failure shows the log's end.
logged = echo "$(1) (log: $(BUILD)/$(2).log)"; mkdir -p $(BUILD); { $(3); } > $(BUILD)/$(2).log 2>&1 || \
	{ tail -n 40 $(BUILD)/$(2).log; echo "failed: $(1) (whole log: $(BUILD)/$(2).log)"; exit 1; }

.PHONY: all install solvers browser run serve test lint bench clean

all: install solvers

# torch is pinned to the CPU build that lies on these machines' disk (any other spec
# downloads a multi-GB CUDA build); the project itself is installed in editable mode, with
# the library versions its results were made with (constraints.txt).
$(STAMP): pyproject.toml constraints.txt
	@$(call logged,installing the Python package (torch CPU build and the project),pip,\
		$(PYTHON) -m pip install -c constraints.txt torch==2.13.0 && $(PYTHON) -m pip install -c constraints.txt -e '.[test]')
	@touch $(STAMP)

# The numba kernels, compiled once into numba's cache (beside their sources), so that the
# first experiment does not pay for the compilation: the worker's (its first maps) and
# pyribs' evolution strategies' (the search loop, which the workers wait for).
KERNELS := $(BUILD)/.kernels-compiled
KERNEL_SOURCES := $(shell grep -rl --include='*.py' 'numba.njit' workers mapf 2>/dev/null) \
	services/_es_kernels.py services/_precompile.py
$(KERNELS): $(STAMP) $(KERNEL_SOURCES)
	@$(call logged,compiling the worker's numba kernels,kernels,$(PYTHON) -m workers._precompile)
	@$(call logged,compiling the evolution strategies' numba kernels,es-kernels,$(PYTHON) -m services._precompile)
	@touch $(KERNELS)

install: $(STAMP) $(KERNELS)

solvers:
	@$(call logged,building the C++ solvers,solvers,\
		{ command -v cmake >/dev/null || $(PYTHON) -m pip install cmake; } && \
		cmake -S solvers -B $(BUILD) -DCMAKE_BUILD_TYPE=Release && cmake --build $(BUILD) -j2)

# The main job: start the coordinator (local Ray, SQLite under $(DATA)), submit
# configs/quick.yaml over HTTP, follow it to the end, stop the server.
run: install solvers
	@mkdir -p $(DATA)
	@$(PYTHON) -m api.cli serve --port $(PORT) --data-dir $(DATA) > $(DATA)/server.log 2>&1 & \
	server=$$!; trap 'kill $$server 2>/dev/null; wait $$server 2>/dev/null' EXIT; \
	echo "coordinator on http://127.0.0.1:$(PORT) (log: $(DATA)/server.log)"; \
	$(PYTHON) -m api.cli submit configs/quick.yaml --url http://127.0.0.1:$(PORT) --wait-for-server 180; \
	status=$$?; echo "the coordinator stops now; \`make serve\` serves the same data again (docs at /docs)"; exit $$status

serve: install solvers
	$(PYTHON) -m api.cli serve --port $(PORT) --data-dir $(DATA)

# The dashboard's browser test drives Debian's headless Chromium; installed here (as root,
# with apt-get) where it is missing. Where it cannot be, the test skips and says why.
browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing chromium and chromium-driver (apt-get) for the dashboard's browser test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null) \
	    || echo "could not install chromium: the browser test will skip"; \
	else echo "chromium is missing and cannot be installed here (needs root and apt-get): the browser test will skip"; fi

test: install solvers browser
	$(PYTHON) -m pytest -q

# Lint and import order (ruff, settings in pyproject.toml); C++ layout (clang-format, .clang-format).
lint: install
	$(PYTHON) -m ruff check .
	clang-format --dry-run -Werror $$(git ls-files 'solvers/*.cpp' 'solvers/*.hpp')

bench: install solvers
	$(PYTHON) benchmarks/bench_quick.py
	$(PYTHON) benchmarks/bench_es.py

clean:
	rm -rf $(BUILD) $(DATA)
