# teleopd: every target bootstraps .venv itself, so a bare machine needs only python3.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv sim test test-sitl test-install test-study test-desktop test-commands test-fast bench soak soak-short lint clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[test]'
	$(VENV)/bin/teleopd warmup
	touch $(STAMP)

venv: $(STAMP)

sim: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(VENV)/bin/teleopd sim

# extra pytest options for every tier, e.g. `make test PYTEST_ARGS=--durations=15` (.ci/run)
PYTEST_ARGS ?=

# two workers (pytest-xdist); the real-time tests share one of them (tests/conftest.py)
test: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 2 --dist loadgroup -m "not sitl and not field_install and not study and not desktop and not commands" $(PYTEST_ARGS)

# the real autopilots (PX4 and ArduCopter SITL from ../shared/sitl or $$TELEOPD_SITL_DIR; skips
# without them): one worker per autopilot, each on its own SITL instance (tests/sitl/conftest.py)
test-sitl: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 2 --dist loadgroup -m sitl tests/sitl $(PYTEST_ARGS)

# every teleopd command and benchmark run with the flags the docs show (short durations)
test-commands: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 0 -m commands tests/test_commands_smoke.py $(PYTEST_ARGS)

# a whole study flown end to end: headless (the simulated pilot through an SDL virtual joystick,
# its report in chromium) and by a person's keys on a real X server (Xvfb, xdotool)
test-study: $(STAMP)
	SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 2 --dist loadgroup -m study $(PYTEST_ARGS)

# the README's field install made in a fresh venv (pip from the registry, about a minute), and
# the commands the README names run there (tests/test_field_install.py)
test-install: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 0 -m field_install tests/test_field_install.py

# the study as a person flies it: a real X server (Xvfb), key events from xdotool, the window
# read back by pixels (ImageMagick's import of the screen, cut to the window), and an SDL
# virtual joystick as the person's stick (tests/desktop; skips saying so without Xvfb, xdotool,
# import or xwininfo; .ci/run installs them). One worker: the flights run on the wall clock.
test-desktop: $(STAMP)
	$(PY) -m pytest -q -n 0 -m desktop tests/desktop $(PYTEST_ARGS)

test-fast: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m pytest -q -n 2 --dist loadgroup -m "not slow and not integration and not sitl and not field_install and not study and not desktop and not commands"

bench: $(STAMP)
	$(VENV)/bin/teleopd bench lwpr --case cross --json
	$(VENV)/bin/teleopd bench queue --json
	$(VENV)/bin/teleopd bench engine --json

soak: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(VENV)/bin/teleopd bench soak --sim-seconds 3600 --json

soak-short: $(STAMP)
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(VENV)/bin/teleopd bench soak --sim-seconds 120 --json

lint: $(STAMP)
	$(VENV)/bin/ruff check spec intent vehicle daemon sim lab bench tests

clean:
	rm -rf $(VENV) build *.egg-info
