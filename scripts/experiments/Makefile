# The paper's experiments (docs/experiments.md): figures 5, 8, 9 and 11, a time-to-error table,
# the stall levels of RGB and XYZ, the cost ratio and the idle guard. Run from the repository
# root through the top-level Makefile (which builds bin/tristim first):
#
#   make experiments                 the paper's 640x480, 30 s a method (SCALE=full, the default)
#   make experiments SCALE=paper     160x120 at the paper's per-pixel budget, 37.5 s a method
#   make experiments SCALE=quick     160x120 and 5 s: the whole pipeline in minutes
#   ... RES=WxH TIME=SEC             override the scale's resolution and time per method
#   make -j2 experiments ...         references and long renders two at a time (one thread each)
#   make -f scripts/experiments/Makefile slurm-refs SCALE=... [SLURM_TASKS=8] [SBATCH_ARGS=...]
#                                    the references as Slurm arrays; then `make experiments`
#
# Per scene: a reference in two independent halves (samples or passes [0, N/2) and [N/2, N) of
# one sequence, each checkpointed, so a stopped run resumes), merged exactly, with its error
# estimate from the halves' difference (ppm: also its radius bias, from a second reference of
# N/8 passes, twice the first radius and another seed); two independent long renders of each biased mode (RGB, XYZ),
# whose products against the halves give its stall level; then, one at a time and alone, for
# each method an idle calibration and right after it the method for the same wall time with its
# error curve and its CPU time and load; then scripts/experiments.py
# report draws the figures and tables into $(OUT). References and long renders live in
# out/experiments/refs/, named by a key of what determines their image (scripts/experiments.py key:
# the scene's files, the settings, the binary's rendering version), so a rebuild that changes no
# image keeps them; calibrations and method runs are made again whenever bin/tristim is rebuilt
# (they measure its speed). Nothing here is part of the build or of make test.

SCALE ?= full
TRISTIM := bin/tristim
PY := python3 scripts/experiments.py
REFS := out/experiments/refs
SCENES := dispersion cornell thinfilm
# The paper's RGB, XYZ, Spectral, Proposed(1) and Proposed(5), then tristim's own estimators
# (auto: the mode its pilot chooses, the pilot inside the method's time); `_` stands for `:`
# in file names.
METHODS := rgb xyz spectral_400 tristimulus_1 tristimulus_5 tristimulus-mis_1 hero_15 auto
# The biased modes, whose stall level is measured.
BIASED := rgb xyz

# Which integrator each scene uses and why: docs/experiments.md.
INTEGRATOR_dispersion := ppm
INTEGRATOR_cornell := pt
INTEGRATOR_thinfilm := pt
# Reference modes: unbiased and efficient on the scene (hero:15 under the spiky F12).
REFMODE_dispersion := spectral:16
REFMODE_cornell := spectral:16
REFMODE_thinfilm := hero:15

ifeq ($(filter quick paper full,$(SCALE)),)
$(error SCALE must be quick, paper or full, got '$(SCALE)')
endif
# $(call pick,QUICK,PAPER,FULL): the setting of this scale.
pick = $(if $(filter quick,$(SCALE)),$(1),$(if $(filter paper,$(SCALE)),$(2),$(3)))
SCALE_RES := $(call pick,160x120,160x120,640x480)
# paper: 10 minutes at 640x480 is 37.5 s at 160x120 (16 times fewer pixels), per core.
SCALE_TIME := $(call pick,5,37.5,30)
RES := $(SCALE_RES)
TIME := $(SCALE_TIME)
# Samples (pt) or passes (ppm) of each reference: docs/experiments.md, "References".
REF_N_dispersion := $(call pick,1000,64000,4500)
REF_N_cornell := $(call pick,2048,24576,2048)
REF_N_thinfilm := $(call pick,1536,32768,1024)
PHOTONS_dispersion := $(call pick,50000,50000,200000)
# The ppm reference's first radius: 3 pixel footprints (tristim's default: 0.183 at 160x120,
# 0.0458 at 640x480), at paper scale half of it, since its radius bias grows as r^2 while its
# noise falls only as 1/r. Its second reference (the radius bias's estimate) starts at
# BIAS_RADIUS_FACTOR times it and takes REF_N / 8 passes.
REF_RADIUS_dispersion := $(call pick,0.183,0.0915,0.0458)
BIAS_RADIUS_FACTOR := 2
# Samples (passes) of each of the biased modes' two long renders: together about 4 (quick) or
# 16 (paper, full) times what the method reaches in TIME on an idle core.
BIAS_N_dispersion := $(call pick,200,8000,480)
BIAS_N_cornell := $(call pick,250,6000,280)
BIAS_N_thinfilm := $(call pick,500,7200,360)
# Seeds: the references use the scene's (1); the methods and their calibrations 2; the long
# renders 3 and 4; the second ppm reference 5. Renders of one seed share pixel
# positions whatever their mode, so nothing is compared with a render of its own seed.
SEED_METHODS := 2
SEED_LONG0 := 3
SEED_LONG1 := 4
SEED_SECOND := 5
ALPHA := 0.7
# Idle calibration: a method's render alone, the run's command for the same TIME (its error
# curve every EVERY seconds included), once the 1-minute load average is at most CAL_MAX_LOAD,
# waiting up to CAL_WAIT seconds for it (and recording it either way). The same command,
# because the curve's evaluations cost a 160x120 pt render about an eighth of its samples and
# a render's first second (loading, the first samples) is dearer than the rest: a shorter or
# uninstrumented calibration made runs on an idle machine look 80-220 % as fast as it.
CAL_MAX_LOAD ?= 1.5
CAL_WAIT ?= $(call pick,5,300,300)
GUARD ?= 0.9
# A run below GUARD of its calibration is made again, with a fresh calibration first, up to
# GUARD_RETRIES times (the host's drift over a few minutes spans about 80-120 %); the report
# names every method that needed it, and flags one still below GUARD.
GUARD_RETRIES ?= 1
EVERY := $(shell python3 -c 'print($(TIME) / 40)')
SLURM_TASKS ?= 8
SBATCH_ARGS ?=

# Output of this scale; a RES= or TIME= override gets its own.
OUT := out/experiments/$(SCALE)$(if $(filter-out $(SCALE_RES)@$(SCALE_TIME),$(RES)@$(TIME)),-$(RES)-$(TIME)s)

.DELETE_ON_ERROR:
.PHONY: all slurm-refs
.DEFAULT_GOAL := all

comma := ,
limit_pt := --spp 0
limit_ppm := --passes 0

# $(call scene_rules,NAME): the reference, its error estimates and the method renders of NAME.
define scene_rules
$(1)_PHOTONS := $$(if $$(PHOTONS_$(1)),--photons $$(PHOTONS_$(1)),)
$(1)_REF_RADIUS := $$(if $$(REF_RADIUS_$(1)),--radius $$(REF_RADIUS_$(1)),)
$(1)_SECOND_N := $$(shell expr $$(REF_N_$(1)) / 8)
$(1)_SECOND_RADIUS := $$(if $$(REF_RADIUS_$(1)),--radius $$(shell python3 -c \
    'print($$(REF_RADIUS_$(1)) * $(BIAS_RADIUS_FACTOR))'),)
$(1)_KEY := $$(shell $(PY) key scenes/$(1).yaml $(TRISTIM) -- $(RES) $$(INTEGRATOR_$(1)) \
    $$(REFMODE_$(1)) $$(REF_N_$(1)) $$(PHOTONS_$(1)) $$($(1)_REF_RADIUS))
$$(if $$($(1)_KEY),,$$(error no key for scenes/$(1).yaml: see the message above))
$(1)_REF := $(REFS)/$(1)-$$($(1)_KEY)
$(1)_SECOND_KEY := $$(shell $(PY) key scenes/$(1).yaml $(TRISTIM) -- $(RES) \
    $$(INTEGRATOR_$(1)) $$(REFMODE_$(1)) $$($(1)_SECOND_N) $$(PHOTONS_$(1)) \
    $$($(1)_SECOND_RADIUS) seed $(SEED_SECOND))
$(1)_SECOND := $(REFS)/$(1)-second-$$($(1)_SECOND_KEY)
$(1)_RUN := $(OUT)/runs/$(1)-$$($(1)_KEY)-$(TIME)s
$(1)_PART := $(PY) part scenes/$(1).yaml --integrator $$(INTEGRATOR_$(1)) --resolution $(RES) \
    $$($(1)_PHOTONS) --tristim $(TRISTIM)

$$($(1)_REF)/half%.exr:
	@mkdir -p $$(@D)
	$$($(1)_PART) $$@ --mode $$(REFMODE_$(1)) $$($(1)_REF_RADIUS) \
	    --total $$(REF_N_$(1)) --index $$* --parts $$(@D)/ref.exr.parts --tasks $(SLURM_TASKS)

$$($(1)_SECOND)/second%.exr:
	@mkdir -p $$(@D)
	$$($(1)_PART) $$@ --mode $$(REFMODE_$(1)) $$($(1)_SECOND_RADIUS) \
	    --total $$($(1)_SECOND_N) --index $$* --seed $(SEED_SECOND)

$$($(1)_REF)/ref.exr: $$($(1)_REF)/half0.exr $$($(1)_REF)/half1.exr
	$(TRISTIM) merge $$@ $$^
	@echo "$$(REF_N_$(1)) $$(if $$(filter ppm,$$(INTEGRATOR_$(1))),passes of \
	    $$(PHOTONS_$(1)) photons (global radius schedule$$(if $$(REF_RADIUS_$(1)),$$(comma) \
	    first radius $$(REF_RADIUS_$(1)))),samples per pixel) of \
	    \`$$(REFMODE_$(1))\` ($$(INTEGRATOR_$(1))) at $(RES), in two halves of \
	    $$$$(($$(REF_N_$(1)) / 2)); \`$$(@D)\`." > $$(@D)/plan.txt

$$($(1)_REF)/referr.json: $$($(1)_REF)/ref.exr
	$(PY) referr scenes/$(1).yaml $$(@D)/half0.exr $$(@D)/half1.exr $$@ --tristim $(TRISTIM)

$$($(1)_SECOND)/refbias-$$($(1)_KEY).json: $$($(1)_REF)/ref.exr $$($(1)_SECOND)/second0.exr \
    $$($(1)_SECOND)/second1.exr
	$(PY) refbias scenes/$(1).yaml $$($(1)_REF) $$(@D)/second0.exr $$(@D)/second1.exr $$@ \
	    --passes $$(REF_N_$(1)) --second $$($(1)_SECOND_N) \
	    --radius-factor $(BIAS_RADIUS_FACTOR) --alpha $(ALPHA) --tristim $(TRISTIM)

# A method's render, its command (for the report) and its idle calibration.
$(1)_RENDER = $(TRISTIM) render scenes/$(1).yaml --integrator $$(INTEGRATOR_$(1)) \
    $$(limit_$$(INTEGRATOR_$(1))) --wavelengths $$(subst _,:,$$*) --threads 1 \
    --resolution $(RES) --seed $(SEED_METHODS) $$($(1)_PHOTONS)

$$($(1)_RUN)/%.csv: $$($(1)_REF)/ref.exr $(TRISTIM) | $(OUT)/calib/$(1)-%.json
	@mkdir -p $$(@D)
	$(PY) run $$(basename $$@).run.json --calibration $(OUT)/calib/$(1)-$$*.json \
	    --guard $(GUARD) --retries $(GUARD_RETRIES) --wait $(CAL_WAIT) \
	    -- $$($(1)_RENDER) --time $(TIME) --reference $$< \
	    --curve $$@.part --curve-every $(EVERY) -o $$(basename $$@).exr --quiet
	@mv $$@.part $$@

$(OUT)/calib/$(1)-%.json: $$($(1)_REF)/ref.exr $(TRISTIM)
	@mkdir -p $$(@D)
	$(PY) calibrate $$@ --max-load $(CAL_MAX_LOAD) --wait $(CAL_WAIT) -- $$($(1)_RENDER) \
	    --time $(TIME) --explain-wavelengths --reference $$< \
	    --curve $$(basename $$@).csv --curve-every $(EVERY) -o $$(basename $$@).exr --quiet

$$($(1)_RUN)/methods.txt: scripts/experiments/Makefile
	@mkdir -p $$(@D)
	@echo "$(subst _,:,$(METHODS))" > $$@
	@echo "tristim render scenes/$(1).yaml --integrator $$(INTEGRATOR_$(1)) \
	    $$(limit_$$(INTEGRATOR_$(1))) --time $(TIME) --wavelengths MODE --threads 1 \
	    --resolution $(RES) --seed $(SEED_METHODS)$$(if $$($(1)_PHOTONS), $$($(1)_PHOTONS)) \
	    --reference REF.exr --curve MODE.csv --curve-every $(EVERY)" > $$(@D)/command.txt

$(1)_PRE_CAL := $$($(1)_REF)/referr.json \
    $$(if $$(filter ppm,$$(INTEGRATOR_$(1))),$$($(1)_SECOND)/refbias-$$($(1)_KEY).json)
$(1)_OUTPUTS := $$($(1)_RUN)/methods.txt $$(patsubst %,$$($(1)_RUN)/%.csv,$(METHODS))
$(1)_REPORT_ARGS := --scene $(1)=$$($(1)_RUN):$$($(1)_REF) \
    $$(if $$(filter ppm,$$(INTEGRATOR_$(1))),--refbias $(1)=$$($(1)_SECOND)/refbias-$$($(1)_KEY).json)
endef

# $(call long_rules,SCENE,MODE): MODE's two long renders on SCENE (the method's settings, other
# seeds) and its stall level against SCENE's reference.
define long_rules
$(1)_$(2)_KEY := $$(shell $(PY) key scenes/$(1).yaml $(TRISTIM) -- $(RES) $$(INTEGRATOR_$(1)) \
    $(2) $$(BIAS_N_$(1)) $$(PHOTONS_$(1)) seeds $(SEED_LONG0) $(SEED_LONG1))
$$(if $$($(1)_$(2)_KEY),,$$(error no key for scenes/$(1).yaml, $(2): see the message above))
$(1)_$(2)_LONG := $(REFS)/$(1)-long-$(2)-$$($(1)_$(2)_KEY)

$$($(1)_$(2)_LONG)/long%.exr:
	@mkdir -p $$(@D)
	$$($(1)_PART) $$@ --mode $(2) --count $$(BIAS_N_$(1)) \
	    --seed $$(if $$(filter 0,$$*),$(SEED_LONG0),$(SEED_LONG1))

$$($(1)_$(2)_LONG)/stall-$$($(1)_KEY).json: $$($(1)_$(2)_LONG)/long0.exr \
    $$($(1)_$(2)_LONG)/long1.exr $$($(1)_REF)/ref.exr
	$(PY) stall scenes/$(1).yaml $$($(1)_REF) $$(@D)/long0.exr $$(@D)/long1.exr $$@ \
	    --tristim $(TRISTIM)

$(1)_PRE_CAL += $$($(1)_$(2)_LONG)/stall-$$($(1)_KEY).json
$(1)_REPORT_ARGS += --stall $(1):$(2)=$$($(1)_$(2)_LONG)/stall-$$($(1)_KEY).json
endef

CALS := $(foreach s,$(SCENES),$(foreach m,$(METHODS),$(OUT)/calib/$(s)-$(m).json))
$(foreach s,$(SCENES),$(eval $(call scene_rules,$(s))))
$(foreach s,$(SCENES),$(foreach m,$(BIASED),$(eval $(call long_rules,$(s),$(m)))))

# Scene 1 must paint a rainbow: the check runs on its reference (exit 1 is a failed check,
# recorded in the JSON and the report; it does not stop the run).
$(dispersion_REF)/rainbow.json: $(dispersion_REF)/ref.exr
	python3 scripts/rainbow_check.py $< --scene scenes/dispersion.yaml --json $@ || \
	    test $$? -eq 1

# After every reference and long render, each method's calibration and then at once its run,
# method after method, one render at a time: nothing of this make runs beside a calibration or
# a method, so a method's speed is its own (two renders side by side share the cache and the
# memory bus), and the guard compares it with a calibration made the same way a minute before
# (on a shared virtual machine the host's own speed drifts over half an hour by more than the
# guard allows).
PRE_CAL := $(foreach s,$(SCENES),$($(s)_PRE_CAL)) $(dispersion_REF)/rainbow.json
$(firstword $(CALS)): | $(PRE_CAL)
# $(call chain,A B C ...): B waits for A, C for B, ...
chain = $(if $(word 2,$(1)),$(eval $(word 2,$(1)): | $(word 1,$(1)))$(call chain,$(wordlist 2,$(words $(1)),$(1))))
CALS_AND_RUNS := $(foreach s,$(SCENES),$(foreach m,$(METHODS),$(OUT)/calib/$(s)-$(m).json \
    $($(s)_RUN)/$(m).csv))
$(call chain,$(CALS_AND_RUNS))

$(OUT)/report.md: $(foreach s,$(SCENES),$($(s)_OUTPUTS)) $(PRE_CAL) $(CALS)
	$(PY) report --scale $(SCALE) --out $(OUT) --time $(TIME) --tristim $(TRISTIM) \
	    --calib $(OUT)/calib --guard $(GUARD) $(foreach s,$(SCENES),$($(s)_REPORT_ARGS))

all: $(OUT)/report.md

# The references through Slurm (scripts/slurm/submit.sh): each an array of SLURM_TASKS ranges
# (even, so that the halves are unions of ranges) into REF/ref.exr.parts/; once they have
# finished, `make experiments` makes each half from its ranges instead of rendering it.
slurm-refs:
	$(foreach s,$(SCENES),mkdir -p $($(s)_REF) && TRISTIM=$(abspath $(TRISTIM)) \
	    SBATCH_ARGS='$(SBATCH_ARGS)' scripts/slurm/submit.sh scenes/$(s).yaml \
	    $($(s)_REF)/ref.exr $(REF_N_$(s)) $(SLURM_TASKS) $(INTEGRATOR_$(s)) \
	    --wavelengths $(REFMODE_$(s)) --resolution $(RES) $($(s)_PHOTONS) $($(s)_REF_RADIUS) &&) \
	    true
