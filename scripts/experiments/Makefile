# The paper's experiments (docs/experiments.md): figures 5, 8, 9 and 11 and a time-to-error table.
# Run from the repository root through the top-level Makefile (which builds bin/tristim first):
#
#   make experiments                 the paper's 640x480 (SCALE=full, the default)
#   make experiments SCALE=quick     160x120 and short times: the whole pipeline in minutes
#   make -j2 experiments ...         independent renders in parallel (each on one thread)
#
# Per scene: a reference in two independent halves (samples or passes [0, N/2) and [N/2, N) of
# one sequence, each checkpointed, so a stopped run resumes), merged exactly; its error
# estimate from the halves' difference; then every method for the same wall time with its
# error curve; then scripts/experiments.py report draws the figures and tables into
# out/experiments/$(SCALE)/. A reference lives in out/experiments/refs/<scene>-<key>, the key
# a hash of the binary, the scene and its files, and the reference's options: it is reused
# while they are unchanged. Nothing here is part of the build or of make test.

SCALE ?= full
TRISTIM := bin/tristim
PY := python3 scripts/experiments.py
OUT := out/experiments/$(SCALE)
REFS := out/experiments/refs
SCENES := dispersion cornell thinfilm
# The paper's RGB, XYZ, Spectral, Proposed(1) and Proposed(5), then tristim's own estimators;
# `_` stands for `:` in file names.
METHODS := rgb xyz spectral_400 tristimulus_1 tristimulus_5 tristimulus-mis_1 hero_15

# Which integrator each scene uses and why: docs/experiments.md.
INTEGRATOR_dispersion := ppm
INTEGRATOR_cornell := pt
INTEGRATOR_thinfilm := pt
# Reference modes: unbiased and efficient on the scene (hero:15 under the spiky F12).
REFMODE_dispersion := spectral:16
REFMODE_cornell := spectral:16
REFMODE_thinfilm := hero:15

ifeq ($(filter quick full,$(SCALE)),)
$(error SCALE must be quick or full, got '$(SCALE)')
endif
# $(call pick,QUICK,FULL): the setting of this scale.
pick = $(if $(filter quick,$(SCALE)),$(1),$(2))
RES := $(call pick,160x120,640x480)
TIME := $(call pick,5,30)
REF_N_dispersion := $(call pick,1000,4500)
REF_N_cornell := $(call pick,2048,2048)
REF_N_thinfilm := $(call pick,1536,1024)
PHOTONS_dispersion := $(call pick,50000,200000)
EVERY := $(shell python3 -c 'print($(TIME) / 40)')

.DELETE_ON_ERROR:
.PHONY: all
.DEFAULT_GOAL := all

limit_pt := --spp 0
limit_ppm := --passes 0

# $(call scene_rules,NAME): the reference, its error estimate and the method renders of NAME.
define scene_rules
$(1)_PHOTONS := $$(if $$(PHOTONS_$(1)),--photons $$(PHOTONS_$(1)),)
$(1)_KEY := $$(shell $(PY) key scenes/$(1).yaml $(TRISTIM) $(RES) $$(INTEGRATOR_$(1)) \
    $$(REFMODE_$(1)) $$(REF_N_$(1)) $$(PHOTONS_$(1)))
$(1)_REF := $(REFS)/$(1)-$$($(1)_KEY)
$(1)_RUN := $(OUT)/runs/$(1)-$$($(1)_KEY)-$(TIME)s

$$($(1)_REF)/half%.exr:
	@mkdir -p $$(@D)
	$(PY) half scenes/$(1).yaml $$@ --integrator $$(INTEGRATOR_$(1)) \
	    --mode $$(REFMODE_$(1)) --total $$(REF_N_$(1)) --index $$* --resolution $(RES) \
	    $$($(1)_PHOTONS) --tristim $(TRISTIM)

$$($(1)_REF)/ref.exr: $$($(1)_REF)/half0.exr $$($(1)_REF)/half1.exr
	$(TRISTIM) merge $$@ $$^
	@echo "$$(REF_N_$(1)) $$(if $$(filter ppm,$$(INTEGRATOR_$(1))),passes of \
	    $$(PHOTONS_$(1)) photons (global radius schedule),samples per pixel) of \
	    \`$$(REFMODE_$(1))\` ($$(INTEGRATOR_$(1))) at $(RES), in two halves of \
	    $$$$(($$(REF_N_$(1)) / 2)); \`$$(@D)\`." > $$(@D)/plan.txt

$$($(1)_REF)/referr.json: $$($(1)_REF)/ref.exr
	$(PY) referr scenes/$(1).yaml $$(@D)/half0.exr $$(@D)/half1.exr $$@ --tristim $(TRISTIM)

$$($(1)_RUN)/%.csv: $$($(1)_REF)/ref.exr
	@mkdir -p $$(@D)
	$(TRISTIM) render scenes/$(1).yaml --integrator $$(INTEGRATOR_$(1)) $$(limit_$$(INTEGRATOR_$(1))) \
	    --time $(TIME) --wavelengths $$(subst _,:,$$*) --threads 1 --resolution $(RES) \
	    $$($(1)_PHOTONS) --reference $$< --curve $$@.part --curve-every $(EVERY) \
	    -o $$(basename $$@).exr --quiet
	@mv $$@.part $$@

$$($(1)_RUN)/methods.txt:
	@mkdir -p $$(@D)
	@echo "$(subst _,:,$(METHODS))" > $$@
	@echo "tristim render scenes/$(1).yaml --integrator $$(INTEGRATOR_$(1)) \
	    $$(limit_$$(INTEGRATOR_$(1))) --time $(TIME) --wavelengths MODE --threads 1 \
	    --resolution $(RES)$$(if $$($(1)_PHOTONS), $$($(1)_PHOTONS)) --reference REF.exr \
	    --curve MODE.csv --curve-every $(EVERY)" > $$(@D)/command.txt

$(1)_OUTPUTS := $$($(1)_REF)/referr.json $$($(1)_RUN)/methods.txt \
    $$(patsubst %,$$($(1)_RUN)/%.csv,$(METHODS))
endef

$(foreach s,$(SCENES),$(eval $(call scene_rules,$(s))))

# Scene 1 must paint a rainbow: the check runs on its reference (exit 1 is a failed check,
# recorded in the JSON and the report; it does not stop the run).
$(dispersion_REF)/rainbow.json: $(dispersion_REF)/ref.exr
	python3 scripts/rainbow_check.py $< --scene scenes/dispersion.yaml --json $@ || \
	    test $$? -eq 1

$(OUT)/report.md: $(foreach s,$(SCENES),$($(s)_OUTPUTS)) $(dispersion_REF)/rainbow.json
	$(PY) report --scale $(SCALE) --out $(OUT) --time $(TIME) --tristim $(TRISTIM) \
	    $(foreach s,$(SCENES),--scene $(s)=$($(s)_RUN):$($(s)_REF))

all: $(OUT)/report.md
