# One-command set-up, tests and demo for scara_ros on a machine with Python 3.11 and no ROS.
PYTHON ?= python3
VENV := $(CURDIR)/.venv
BIN := $(VENV)/bin
BUILD := $(CURDIR)/build/scara_interfaces
# DDS stays on this machine; tests and demos claim a ROS_DOMAIN_ID of their own (scara_ros.dds).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp

INTERFACE_SOURCES := $(wildcard scara_interfaces/CMakeLists.txt scara_interfaces/package.xml \
	scara_interfaces/cmake/*.cmake scara_interfaces/srv/*.srv scara_interfaces/action/*.action)
# the sources of a vendored interface package (vendor/PACKAGE): $(call vendored_sources,PACKAGE)
vendored_sources = $(wildcard vendor/$(1)/CMakeLists.txt vendor/$(1)/package.xml \
	vendor/$(1)/*/*.msg vendor/$(1)/*/*.srv vendor/$(1)/*/*.action scara_interfaces/cmake/*.cmake)

.PHONY: setup test test-core lint browser nftables demo docs bench clean
setup: $(VENV)/.scara_ros

$(VENV)/.requirements: requirements.txt requirements-dev.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check \
		-r requirements.txt -r requirements-dev.txt
	touch $@

# interface packages build with CMake from the wheels into the venv's prefix: $(call interfaces,SRC,BUILD)
interfaces = PATH=$(BIN):$$PATH VIRTUAL_ENV=$(VENV) cmake -S $(1) -B $(2) \
		-DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=$(VENV) \
		-DPython3_EXECUTABLE=$(BIN)/python -DBUILD_TESTING=OFF --log-level=WARNING \
	&& PATH=$(BIN):$$PATH cmake --build $(2) --parallel 2 \
	&& cmake --install $(2) > /dev/null

$(VENV)/.scara_interfaces: $(VENV)/.requirements $(INTERFACE_SOURCES)
	$(call interfaces,scara_interfaces,$(BUILD))
	touch $@

# control_msgs and tf2_msgs (no wheels): the distribution's where one can be imported (a
# sourced Jazzy install), else the vendored subset in vendor/, built into the venv (and rebuilt
# there when its sources change): $(call vendored,PACKAGE,MODULE THAT MUST IMPORT)
vendored = if ! $(BIN)/python -c "import $(2)" 2> /dev/null || $(BIN)/python -c \
		"import $(1); assert $(1).__path__[0].startswith('$(VENV)/')"; then \
		$(call interfaces,$(CURDIR)/vendor/$(1),$(CURDIR)/build/$(1)); fi

$(VENV)/.control_msgs: $(VENV)/.requirements $(call vendored_sources,control_msgs)
	$(call vendored,control_msgs,control_msgs.action)
	touch $@

$(VENV)/.tf2_msgs: $(VENV)/.requirements $(call vendored_sources,tf2_msgs)
	$(call vendored,tf2_msgs,tf2_msgs.msg)
	touch $@

$(VENV)/.scara_ros: $(VENV)/.scara_interfaces $(VENV)/.control_msgs $(VENV)/.tf2_msgs \
		setup.py setup.cfg package.xml resource/scara_ros \
		$(wildcard config/* urdf/*) $(shell find scara_ros -type f -not -path "*__pycache__*")
	rm -rf build/lib  # setuptools would reinstall stale copies of deleted modules
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
		--no-build-isolation .
	touch $@

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports --no-cache  # the layers' import contracts in .importlinter

# the pure core (no processes, DDS or browser) but its slow tests: about a minute
CORE := -m "core and not slow"

# everything, then the core again on numpy's baseline SIMD kernels (test/cpu_features.py): a
# test that needs one kernel's rounding fails wherever numpy has a second kernel
test: setup lint browser nftables
	$(BIN)/python -m pytest
	$(BIN)/python test/cpu_features.py $(CORE) -q -p no:cacheprovider

test-core: setup
	$(BIN)/python -m pytest $(CORE)

# Debian packages some tests need, where apt can install them (else those tests skip)
apt_get = command -v $(1) > /dev/null || apt-get install -y -qq $(2) > /dev/null 2>&1 \
		|| (apt-get update -qq && apt-get install -y -qq $(2) > /dev/null 2>&1) \
		|| echo "$(2) could not be installed: $(3) will be skipped"

# Chromium for the panel's browser tests
browser:
	@$(call apt_get,chromium,chromium,the panel's browser tests)

# nftables drops packets between the network-namespace hosts of the network tests
nftables:
	@$(call apt_get,nft,nftables,the lossy-link tests)

demo: setup
	$(BIN)/python -m scara_ros.demo

# docs/parameters.md from the nodes' ParamSpec rows and config/*.yaml (test/test_docs.py checks it)
docs: setup
	$(BIN)/python scripts/params_doc.py

$(VENV)/.requirements-bench: $(VENV)/.requirements requirements-bench.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements-bench.txt
	touch $@

bench: setup $(VENV)/.requirements-bench
	for script in benchmarks/bench_*.py; do $(BIN)/python $$script || exit 1; done

clean:
	rm -rf $(VENV) build
