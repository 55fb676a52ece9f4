# voxgrasp: every target sets up its own virtual environment first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= demo-out
# the three.js bundle inlined into the HTML viewer, built from the npm registry (viewer/package-lock.json)
VIEWER_JS := src/voxgrasp/data/three-bundle.js
BROWSER   := $(VENV)/.browser
# an offscreen GL driver for MuJoCo's camera (sim/camera.py renders through EGL; OSMesa is the fallback)
GL        := $(VENV)/.gl

.PHONY: demo test bench venv viewer browser gl clean pick

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt $(VIEWER_JS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[all]'
	# the held-out objects' meshes: only robosuite's asset files are used, so none of its dependencies
	$(BIN)/python -m pip install --quiet -c constraints.txt --no-deps 'robosuite==1.5.1'
	# the package's bytecode now (pip does it for site-packages; an editable install's sources are compiled on
	# import, and not at all where PYTHONDONTWRITEBYTECODE is set: then every process compiles them, ~0.1 s)
	$(BIN)/python -m compileall -q src/voxgrasp
	# compile the numba kernels into their cache now, not in the user's first plan
	$(BIN)/python -m voxgrasp.core.warmup examples/balanced.toml
	$(BIN)/python -m voxgrasp.robot.warmup
	# and the core's kernels into an extension module, so a plan process need not import numba (core/aot.py)
	$(BIN)/python -m voxgrasp.core.aot examples/balanced.toml
	touch $(STAMP)

viewer: $(VIEWER_JS)

$(VIEWER_JS): viewer/package.json viewer/package-lock.json viewer/entry.js
	cd viewer && npm ci --no-audit --no-fund --loglevel=error
	viewer/node_modules/.bin/esbuild viewer/entry.js --bundle --minify --format=iife --global-name=THREE \
	  --log-level=warning --outfile=$@

# Debian's chromium and chromedriver for the real-browser test of the viewer (skipped where they cannot be had)
browser: $(BROWSER)

$(BROWSER): | $(STAMP)
	@if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then \
	  echo "chromium and chromedriver present"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "installing Debian chromium and chromium-driver for the browser test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver) >/dev/null 2>&1 \
	    || echo "could not install chromium: the browser test will be skipped"; \
	else echo "no chromium and no apt-get as root: the browser test will be skipped"; fi
	@touch $@

gl: $(GL)

$(GL): | $(STAMP)
	@if ldconfig -p 2>/dev/null | grep -q -e libEGL_mesa -e libOSMesa; then \
	  echo "an offscreen GL driver (Mesa EGL or OSMesa) is present"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "installing Debian libegl-mesa0 and libosmesa6 for MuJoCo's offscreen camera"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl-mesa0 libosmesa6) >/dev/null 2>&1 \
	    || echo "could not install them: the camera tests will be skipped"; \
	else echo "no offscreen GL driver and no apt-get as root: the camera tests will be skipped"; fi
	@touch $@

demo: $(STAMP) $(GL)
	$(BIN)/voxgrasp demo --out $(OUT)

# the Katana on its mobile base picks the box in the shipped room, carries and places it (MuJoCo; EGL rendering)
pick: $(STAMP) $(GL)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/voxgrasp pick --object box --out $(OUT)/pick

test: $(STAMP) $(BROWSER) $(GL)
	$(BIN)/lint-imports
	@$(BIN)/python -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest ran no tests" >&2; exit 1; fi; exit $$rc

bench: $(STAMP)
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(BIN)/python -m benchmarks --out docs/bench.md

clean:
	rm -rf $(VENV) $(OUT) build src/*.egg-info .pytest_cache viewer/node_modules $(VIEWER_JS)
