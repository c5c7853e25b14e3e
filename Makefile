# One entry point for a fresh machine: `make demo` and `make test` set everything up from nothing.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMPS := $(VENV)/.stamps
PKG_SOURCES := $(shell find mtaps_ros config launch msg_schemas -type f -not -path '*/__pycache__/*') setup.py setup.cfg package.xml

.PHONY: setup demo test bench reproduce clean

setup: $(STAMPS)/package

$(STAMPS)/deps: requirements.txt requirements-test.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -r requirements.txt -r requirements-test.txt
	mkdir -p $(STAMPS) && touch $@

# The wheels' exported cmake files must be fixed after every (re)install of them, so this follows deps.
$(STAMPS)/interfaces: $(STAMPS)/deps $(wildcard msg_schemas/msg/*.msg) msg_schemas/CMakeLists.txt msg_schemas/package.xml
	mkdir -p build && $(PY) tools/build_interfaces.py > build/interfaces.log 2>&1 || { cat build/interfaces.log; exit 1; }
	touch $@

# Installed the way colcon installs an ament_python package (setup.cfg honoured, scripts in lib/mtaps_ros),
# not with pip, which would put the scripts in bin/ where `ros2 run` does not look. The previous install's
# files go first, so that a module moved or deleted in the source is not left importable in .venv.
$(STAMPS)/package: $(STAMPS)/interfaces $(PKG_SOURCES)
	rm -rf build/lib build/bdist* mtaps_ros.egg-info
	if [ -f build/install_record.txt ]; then \
		while IFS= read -r f; do [ -d "$$f" ] || rm -f "$$f"; done < build/install_record.txt; fi
	$(PY) setup.py -q install --prefix $(VENV) --single-version-externally-managed --record build/install_record.txt > build/install.log 2>&1 || { cat build/install.log; exit 1; }
	ln -sf ../lib/mtaps_ros/mtaps $(VENV)/bin/mtaps
	touch $@

# A new bag name every run: a recorder never overwrites a bag.
demo: setup
	name=demo-$$(date +%Y%m%d-%H%M%S) && \
	$(VENV)/bin/mtaps session config/sessions/demo.yaml --record bags/$$name && \
	$(VENV)/bin/mtaps score bags/$$name --out out/$$name

test: setup
	$(PY) -m mypy
	$(PY) -m pytest test -q --durations=30

bench: setup
	$(PY) bench/rng.py
	$(PY) bench/experiment.py
	$(PY) bench/bag_io.py
	$(PY) bench/nodes_session.py
	$(PY) bench/many_teachers.py

reproduce: setup
	for panel in fig2a fig2b fig2c fig2d fig2e fig2f fig2g; do $(VENV)/bin/mtaps experiment config/experiments/$$panel.yaml --out out/$$panel --jobs 2 || exit 1; done

clean:
	rm -rf $(VENV) build out mtaps_ros.egg-info
