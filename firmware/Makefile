# FuseGrasp edge radar firmware. `make test` builds and runs everything that needs no hardware:
#   host build (unit tests, rangeproc, device program), Cortex-R4F builds (QEMU image, QEMU unit tests,
#   the iwr6843 SDK-free image for the size report), the generated limits header, a bounded fuzz run.
# Targets: all host qemu r4f test test-host test-qemu fuzz fuzz-short size iwr6843 vectors clean
.DEFAULT_GOAL := all
SHELL := /bin/bash

ROOT      := $(abspath ..)
BUILD     := build
PY        ?= $(if $(wildcard $(ROOT)/.venv/bin/python),$(ROOT)/.venv/bin/python,python3)
STOCK_CFG := $(ROOT)/firmware/tests/data/ti-oob-demo-2d.cfg
GEN       := $(BUILD)/generated
LIMITS_H  := $(GEN)/iwr6843_limits.h
LIMITS_TOML := $(ROOT)/host/fusegrasp/config/iwr6843_limits.toml
VEC       := $(BUILD)/vectors
WIRE_VEC  := tests/vectors

CORE_SRC  := $(wildcard core/*.c)
CORE_HDR  := $(wildcard core/*.h) $(LIMITS_H)
TEST_SRC  := $(wildcard tests/*.c)

WARN      := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wno-missing-field-initializers
COMMON    := -std=c99 -pedantic -O2 -g -ffp-contract=off -fno-strict-aliasing $(WARN) -Icore -I$(GEN)

# ---------------------------------------------------------------- host (POSIX, gcc)
HOST      := $(BUILD)/host
HOST_CC   ?= gcc
HOST_CFLAGS := $(COMMON) -D_POSIX_C_SOURCE=200809L
SAN       := -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=all
HOST_OBJ  := $(patsubst core/%.c,$(HOST)/core/%.o,$(CORE_SRC))

# ---------------------------------------------------------------- Cortex-R4F (arm-none-eabi-gcc)
ARM_CC    ?= arm-none-eabi-gcc
ARM_SIZE  ?= arm-none-eabi-size
ARM_ARCH  := -mcpu=cortex-r4f -mfpu=vfpv3-d16 -mfloat-abi=hard -marm
ARM_CFLAGS := $(COMMON) $(ARM_ARCH) -ffunction-sections -fdata-sections
ARM_LDFLAGS := $(ARM_ARCH) -nostartfiles -Wl,--gc-sections --specs=nano.specs --specs=nosys.specs
QEMU_DIR  := $(BUILD)/qemu
R4F_DIR   := $(BUILD)/r4f
ARM_CORE_OBJ := $(patsubst core/%.c,$(QEMU_DIR)/core/%.o,$(CORE_SRC))

QEMU      ?= qemu-system-arm
QEMU_RUN  := $(QEMU) -M versatilepb -cpu cortex-r5f -m 64M -nographic -monitor none -audiodev none,id=n \
             -semihosting-config enable=on,target=native

# ---------------------------------------------------------------- fuzzing (clang libFuzzer)
FUZZ_CC   ?= clang
FUZZ_DIR  := $(BUILD)/fuzz
FUZZ_CFLAGS := -std=c99 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -Icore -I$(GEN)
FUZZ_SECONDS ?= 600
FUZZ_SHORT_SECONDS ?= 10

.PHONY: all host qemu r4f test test-host test-qemu test-tools fuzz fuzz-short fuzz-build size iwr6843 vectors clean

all: host qemu r4f fuzz-build

# ---------------------------------------------------------------- generated limits header
$(LIMITS_H): $(LIMITS_TOML) $(ROOT)/host/fusegrasp/config/limits.py
	@mkdir -p $(GEN)
	cd $(ROOT) && $(PY) -m fusegrasp.config.limits --c-header firmware/$(LIMITS_H)

# ---------------------------------------------------------------- host
host: $(HOST)/test_host $(HOST)/rangeproc $(HOST)/fgdevice

$(HOST)/core/%.o: core/%.c $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) $(SAN) -c $< -o $@

$(HOST)/tests/%.o: tests/%.c $(CORE_HDR) tests/fg_test.h
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) $(SAN) -Itests -Iboard/iwr6843 -c $< -o $@

$(HOST)/board/%.o: board/host/%.c $(CORE_HDR) $(wildcard board/host/*.h)
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) $(SAN) -Iboard/host -Itests -c $< -o $@

$(HOST)/iwr6843/%.o: board/iwr6843/%.c $(CORE_HDR) $(wildcard board/iwr6843/*.h)
	@mkdir -p $(dir $@)
	$(HOST_CC) $(HOST_CFLAGS) $(SAN) -Iboard/iwr6843 -c $< -o $@

$(HOST)/test_host: $(HOST_OBJ) $(patsubst tests/%.c,$(HOST)/tests/%.o,$(TEST_SRC)) $(HOST)/board/test_main_host.o \
                   $(HOST)/iwr6843/adcbuf_layout.o
	$(HOST_CC) $(SAN) $^ -lm -o $@

$(HOST)/rangeproc: $(HOST_OBJ) $(HOST)/board/rangeproc_main.o $(HOST)/board/host_port.o
	$(HOST_CC) $(SAN) $^ -lm -o $@

$(HOST)/fgdevice: $(HOST_OBJ) $(HOST)/board/device_main.o $(HOST)/board/host_port.o
	$(HOST_CC) $(SAN) $^ -lm -o $@

# ---------------------------------------------------------------- QEMU (versatilepb, Cortex-R5F running R4F code)
qemu: $(QEMU_DIR)/fg_qemu.elf $(QEMU_DIR)/test_qemu.elf

$(QEMU_DIR)/core/%.o: core/%.c $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(QEMU_DIR)/tests/%.o: tests/%.c $(CORE_HDR) tests/fg_test.h
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -Itests -Iboard/iwr6843 -c $< -o $@

$(QEMU_DIR)/board/%.o: board/qemu/%.c $(CORE_HDR) $(wildcard board/qemu/*.h)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -Iboard/qemu -Iboard/armv7r -Itests -c $< -o $@

$(QEMU_DIR)/board/%.o: board/qemu/%.S board/armv7r/armv7r_startup.inc
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_ARCH) -Iboard/armv7r -c $< -o $@

QEMU_BOARD := $(QEMU_DIR)/board/startup.o $(QEMU_DIR)/board/semihost.o $(QEMU_DIR)/board/pl011.o

$(QEMU_DIR)/fg_qemu.elf: $(ARM_CORE_OBJ) $(QEMU_BOARD) $(QEMU_DIR)/board/main_qemu.o board/qemu/qemu.ld
	$(ARM_CC) $(ARM_LDFLAGS) -T board/qemu/qemu.ld $(filter %.o,$^) -lm -Wl,-Map,$@.map -o $@

$(QEMU_DIR)/test_qemu.elf: $(ARM_CORE_OBJ) $(QEMU_BOARD) $(patsubst tests/%.c,$(QEMU_DIR)/tests/%.o,$(TEST_SRC)) \
                           $(QEMU_DIR)/board/test_main_qemu.o $(R4F_DIR)/board/adcbuf_layout.o board/qemu/qemu.ld
	$(ARM_CC) $(ARM_LDFLAGS) -T board/qemu/qemu.ld $(filter %.o,$^) -lm -o $@

# ---------------------------------------------------------------- iwr6843 (SDK-free parts, linked for the size report)
r4f: $(R4F_DIR)/fg_iwr6843_nosdk.elf

$(R4F_DIR)/board/%.o: board/iwr6843/%.c $(CORE_HDR) $(wildcard board/iwr6843/*.h)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) -Iboard/iwr6843 -Iboard/armv7r -c $< -o $@

$(R4F_DIR)/board/%.o: board/iwr6843/%.S board/armv7r/armv7r_startup.inc
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_ARCH) -Iboard/armv7r -c $< -o $@

R4F_BOARD := $(R4F_DIR)/board/r4f_startup.o $(R4F_DIR)/board/r4f_pmu.o $(R4F_DIR)/board/adcbuf_layout.o \
             $(R4F_DIR)/board/nosdk_main.o

$(R4F_DIR)/mss_tcm.ld: board/iwr6843/mss_tcm.ld.in $(LIMITS_H)
	@mkdir -p $(dir $@)
	$(ARM_CC) -E -P -x c -I$(GEN) $< -o $@

$(R4F_DIR)/fg_iwr6843_nosdk.elf: $(ARM_CORE_OBJ) $(R4F_BOARD) $(R4F_DIR)/mss_tcm.ld
	$(ARM_CC) $(ARM_LDFLAGS) -T $(R4F_DIR)/mss_tcm.ld $(filter %.o,$^) -lm -Wl,-Map,$@.map -o $@

size: $(R4F_DIR)/fg_iwr6843_nosdk.elf $(QEMU_DIR)/fg_qemu.elf
	$(ARM_SIZE) -A $(R4F_DIR)/fg_iwr6843_nosdk.elf | grep -E '^\.(text|rodata|data|bss|stack)|Total'
	$(ARM_SIZE) $(R4F_DIR)/fg_iwr6843_nosdk.elf $(QEMU_DIR)/fg_qemu.elf

# the SDK port proper: only with TI's mmWave SDK installed
iwr6843:
	@if [ -z "$(MMWAVE_SDK_INSTALL_PATH)" ]; then \
	  echo "iwr6843: set MMWAVE_SDK_INSTALL_PATH to a TI mmWave SDK 3.x install (see board/iwr6843/README.md)"; exit 2; fi
	$(MAKE) -f board/iwr6843/sdk.mk MMWAVE_SDK_INSTALL_PATH=$(MMWAVE_SDK_INSTALL_PATH)

# ---------------------------------------------------------------- vectors and tests
vectors: $(VEC)/.stamp

$(VEC)/.stamp: tests/gen_vectors.py tests/fgref.py
	@mkdir -p $(VEC)
	cd $(ROOT) && $(PY) firmware/tests/gen_vectors.py firmware/$(VEC) --stock-cfg $(STOCK_CFG)
	@touch $@

test-host: $(HOST)/test_host vectors
	$(HOST)/test_host $(VEC) $(WIRE_VEC) $(dir $(STOCK_CFG))

test-qemu: $(QEMU_DIR)/test_qemu.elf vectors
	timeout 300 $(QEMU_RUN) -kernel $(QEMU_DIR)/test_qemu.elf \
	  -append "$(VEC) $(WIRE_VEC) $(dir $(STOCK_CFG))" </dev/null

test-tools: host
	cd $(ROOT) && $(PY) -m pytest -q -p no:cacheprovider firmware/tests/test_host_tools.py

test: all test-host test-qemu test-tools fuzz-short
	@echo "firmware: all tests passed"

# ---------------------------------------------------------------- fuzzing
FUZZERS := $(FUZZ_DIR)/fuzz_cli $(FUZZ_DIR)/fuzz_frame
fuzz-build: $(FUZZERS)

$(FUZZ_DIR)/fuzz_%: fuzz/fuzz_%.c $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $< $(CORE_SRC) -lm -o $@

fuzz-short: $(FUZZERS)
	@for f in cli frame; do mkdir -p $(FUZZ_DIR)/corpus-$$f; \
	  $(FUZZ_DIR)/fuzz_$$f -max_total_time=$(FUZZ_SHORT_SECONDS) -timeout=5 -rss_limit_mb=1024 \
	    -print_final_stats=1 $(FUZZ_DIR)/corpus-$$f $$(if [ $$f = frame ]; then echo $(WIRE_VEC); else echo fuzz/seeds/cli; fi) 2>$(FUZZ_DIR)/fuzz_$$f.log \
	    || { tail -40 $(FUZZ_DIR)/fuzz_$$f.log; exit 1; }; \
	  grep -E 'stat::number_of_executed_units|stat::peak_rss' $(FUZZ_DIR)/fuzz_$$f.log | sed "s/^/fuzz_$$f: /"; done

fuzz: $(FUZZERS)
	@for f in cli frame; do mkdir -p $(FUZZ_DIR)/corpus-$$f; \
	  $(FUZZ_DIR)/fuzz_$$f -max_total_time=$(FUZZ_SECONDS) -timeout=5 -rss_limit_mb=2048 -print_final_stats=1 \
	    $(FUZZ_DIR)/corpus-$$f $$(if [ $$f = frame ]; then echo $(WIRE_VEC); else echo fuzz/seeds/cli; fi) || exit 1; done

clean:
	rm -rf $(BUILD)
