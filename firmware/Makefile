# solartrack firmware: the Nucleo-F411RE image and the QEMU (netduinoplus2) image.
#
#   make                 both images into build/nucleo/ and build/qemu/ (.elf .bin .map)
#   make nucleo | qemu   one image
#   make qemu-lockstep   the QEMU image whose clock is the loop's (build/qemu-lockstep/): it
#                        sends TELEMETRY, waits for the COMMAND and applies it over the same
#                        period, like `solartrack board --clock lockstep`
#   make host-test       the host tests (CMake + ctest, gcc, sanitizers) in build/host/
#   make sim-params      rewrite src/sim_params.h from the Python configuration
#   make qemu SIM_CASE=undisturbed   a QEMU image of another solartrack_sim case (header
#                        generated into the build directory with the venv's python)
#   make BUILD=/tmp/fw   build somewhere else (the pytest wrappers do); V=1 shows commands
#
# Each image prints its flash and RAM use (arm-none-eabi-size; RAM is .data + .bss, the stack
# takes the rest of the 128 KB).

BUILD ?= build
V ?= 0
Q := $(if $(filter 1,$(V)),,@)
CROSS ?= arm-none-eabi-
CC := $(CROSS)gcc
OBJCOPY := $(CROSS)objcopy
SIZE := $(CROSS)size
PYTHON ?= $(abspath ../.venv/bin/python)
FLASH_BYTES := 524288
RAM_BYTES := 131072

CPU := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
CFLAGS := $(CPU) -std=c99 -Os -g3 -Wall -Wextra -Werror -Wshadow -Wundef -Wdouble-promotion \
          -ffunction-sections -fdata-sections -fno-common -ffp-contract=off \
          -ffreestanding -fno-builtin-printf -MMD -MP
INCLUDES := -Isrc -Icommon
LDFLAGS := $(CPU) -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections \
           -Wl,--no-warn-rwx-segments -Lcommon
LDLIBS := -lm

COMMON_SRCS := src/protocol.c src/watchdog.c src/app.c common/startup.c common/clock.c
NUCLEO_SRCS := $(COMMON_SRCS) nucleo/board.c
QEMU_SRCS := $(COMMON_SRCS) src/plant_model.c qemu/board.c

NUCLEO_OBJS := $(patsubst %.c,$(BUILD)/nucleo/obj/%.o,$(NUCLEO_SRCS))
QEMU_OBJS := $(patsubst %.c,$(BUILD)/qemu/obj/%.o,$(QEMU_SRCS))
LOCKSTEP_OBJS := $(patsubst %.c,$(BUILD)/qemu-lockstep/obj/%.o,$(QEMU_SRCS))

.PHONY: all nucleo qemu qemu-lockstep host-test sim-params print-cflags clean

all: nucleo qemu

nucleo: $(BUILD)/nucleo/solartrack.bin
	@$(call report,nucleo,$(BUILD)/nucleo/solartrack.elf)

qemu: $(BUILD)/qemu/solartrack.bin
	@$(call report,qemu,$(BUILD)/qemu/solartrack.elf)

qemu-lockstep: $(BUILD)/qemu-lockstep/solartrack.bin
	@$(call report,qemu-lockstep,$(BUILD)/qemu-lockstep/solartrack.elf)

# Berkeley format: text data bss. Flash holds text + data, RAM data + bss.
define report
$(SIZE) $(2) && $(SIZE) $(2) | awk -v name=$(1) 'NR == 2 { \
  flash = $$1 + $$2; ram = $$2 + $$3; \
  printf "firmware %s: flash %d of %d bytes (%.1f %%), RAM %d of %d bytes (%.1f %%)\n", \
  name, flash, $(FLASH_BYTES), 100 * flash / $(FLASH_BYTES), ram, $(RAM_BYTES), \
  100 * ram / $(RAM_BYTES) }'
endef

$(BUILD)/nucleo/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      nucleo/$<"
	$(Q)$(CC) $(CFLAGS) -Inucleo $(INCLUDES) -c $< -o $@

ifneq ($(SIM_CASE),)
QEMU_GEN := $(BUILD)/qemu/gen
QEMU_INC := -I$(QEMU_GEN)
$(QEMU_GEN)/sim_params.h: FORCE
	@mkdir -p $(dir $@)
	$(PYTHON) tools/gen_sim_params.py --case $(SIM_CASE) --output $@.new
	@cmp -s $@.new $@ || mv $@.new $@; rm -f $@.new
$(BUILD)/qemu/obj/qemu/board.o: $(QEMU_GEN)/sim_params.h
$(BUILD)/qemu-lockstep/obj/qemu/board.o: $(QEMU_GEN)/sim_params.h
FORCE:
endif

$(BUILD)/qemu/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      qemu/$<"
	$(Q)$(CC) $(CFLAGS) $(QEMU_INC) -Iqemu $(INCLUDES) -DSOLARTRACK_QEMU=1 -c $< -o $@

$(BUILD)/qemu-lockstep/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      qemu-lockstep/$<"
	$(Q)$(CC) $(CFLAGS) $(QEMU_INC) -Iqemu $(INCLUDES) -DSOLARTRACK_QEMU=1 -DSIM_LOCKSTEP=1 \
	  -c $< -o $@

$(BUILD)/nucleo/solartrack.elf: $(NUCLEO_OBJS) nucleo/nucleo.ld common/sections.ld
	@echo "  LD      $@"
	$(Q)$(CC) $(LDFLAGS) -Tnucleo/nucleo.ld -Wl,-Map=$(BUILD)/nucleo/solartrack.map \
	  $(NUCLEO_OBJS) $(LDLIBS) -o $@

$(BUILD)/qemu/solartrack.elf: $(QEMU_OBJS) qemu/qemu.ld common/sections.ld
	@echo "  LD      $@"
	$(Q)$(CC) $(LDFLAGS) -Tqemu/qemu.ld -Wl,-Map=$(BUILD)/qemu/solartrack.map \
	  $(QEMU_OBJS) $(LDLIBS) -o $@

$(BUILD)/qemu-lockstep/solartrack.elf: $(LOCKSTEP_OBJS) qemu/qemu.ld common/sections.ld
	@echo "  LD      $@"
	$(Q)$(CC) $(LDFLAGS) -Tqemu/qemu.ld -Wl,-Map=$(BUILD)/qemu-lockstep/solartrack.map \
	  $(LOCKSTEP_OBJS) $(LDLIBS) -o $@

%.bin: %.elf
	$(Q)$(OBJCOPY) -O binary $< $@

host-test:
	cmake -S test -B $(BUILD)/host -DCMAKE_BUILD_TYPE=Debug
	cmake --build $(BUILD)/host -j2
	ctest --test-dir $(BUILD)/host --output-on-failure

sim-params:
	$(PYTHON) tools/gen_sim_params.py

print-cflags:
	@echo $(CFLAGS) $(INCLUDES)

clean:
	rm -rf $(BUILD)

-include $(NUCLEO_OBJS:.o=.d) $(QEMU_OBJS:.o=.d) $(LOCKSTEP_OBJS:.o=.d)
