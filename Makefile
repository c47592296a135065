# The two commands a newcomer needs: `make serve` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PORT   ?= 8000
HOST   ?= 127.0.0.1
DATA   ?= ./data
TOKEN  ?=

.PHONY: install serve test test-fast bench lint schemas owl clean

# Quiet: pip's and the build backend's chatter goes to $(VENV)/install.log, shown only on failure.
$(BIN)/.installed: pyproject.toml
	@echo "taskkb: installing into $(VENV) (log: $(VENV)/install.log)"
	@$(PYTHON) -m venv $(VENV)
	@{ $(BIN)/python -m pip install --quiet --upgrade pip && \
	   $(BIN)/python -m pip install --quiet -e '.[test]'; } > $(VENV)/install.log 2>&1 \
	   || { tail -n 40 $(VENV)/install.log; echo "taskkb: install failed (whole log: $(VENV)/install.log)"; exit 1; }
	@touch $@

install: $(BIN)/.installed

serve: install
	@$(BIN)/taskkb serve --host $(HOST) --port $(PORT) --data $(DATA) --load-bundled $(if $(TOKEN),--token $(TOKEN))

test: install
	$(BIN)/python -m pytest

test-fast: install
	$(BIN)/python -m pytest -m "not slow"

# every speed target of issue 15 as a ratio, in one run (about 2 minutes); bench-all: each bench at full size
bench: install
	$(BIN)/python bench/bench_targets.py

bench-all: install
	@for f in bench/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

lint: install
	$(BIN)/ruff check .

schemas: install
	$(BIN)/taskkb schemas schemas/

# ontology/taskkb.owl (RDF/XML for owlready2 and Protégé) from ontology/taskkb.ttl + alignment.ttl
owl: install
	$(BIN)/python -m ontology.owl_document --write

clean:
	rm -rf $(VENV) build *.egg-info
