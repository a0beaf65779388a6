# SPDX-License-Identifier: GPL-2.0 OR MIT
#
# Device-tree blobs for the DE10-Nano and for the QEMU guest tests.
#   socfpga/   the board tree; Buildroot copies exactly this directory over the kernel's
#              arch/arm/boot/dts (BR2_LINUX_KERNEL_CUSTOM_DTS_DIR), so keep only dts/dtsi here
#   qemu/      fragments and a minimal tree for the kmod guest tests
#   bindings/  dt-schema bindings (uvdar,uvdar-irq by kmod/, ikwzm,u-dma-buf here)
#
#   make -C dts              build every blob into $(O) (default $(UVDAR_LAB)/dts)
#   make -C dts validate     dt-doc-validate the bindings, dt-validate every blob against them
#   make -C dts clean
#
# Inputs: linux-source-6.1 as extracted by scripts/setup.d/30-linux-source.sh (the socfpga and
# vexpress .dtsi files and include/dt-bindings), qemu-system-arm (virt dumps its own tree) and
# fdtoverlay/dtc from device-tree-compiler. The dtschema venv comes from 35-dtschema.sh.
#
# Warnings: dtc runs with all of its default checks on, and any warning fails the build unless
# upstream-warnings.txt waives it. The waivers are exact (file, check, node, message) and cover
# only six nodes of linux-source-6.1's socfpga.dtsi that fail simple_bus_reg (/soc children
# without reg, "l3regs@0xff800000"); the kernel's own build hides that check unless W=1.
# Turning the check off instead would also hide it for our nodes under /soc.
# Upstream base trees (QEMU's virt dump, vexpress-v2p-ca9) are never recompiled with our
# nodes: ours are compiled as overlays, warnings on, and merged with fdtoverlay.

REPO ?= $(abspath $(CURDIR)/..)
UVDAR_LAB ?= $(REPO)/.lab
KSRC ?= $(UVDAR_LAB)/linux-source-6.1
O ?= $(UVDAR_LAB)/dts
VENV ?= $(UVDAR_LAB)/venv-tools

CPP ?= cpp
DTC ?= dtc
FDTOVERLAY ?= fdtoverlay
QEMU ?= qemu-system-arm
# The virt tree depends on -cpu and -smp; the guest tests must boot with the same ones.
QEMU_VIRT_OPTS ?= -cpu cortex-a15 -smp 2 -m 512

DTC_FLAGS = -I dts -O dtb -b 0
CPP_FLAGS = -nostdinc -undef -D__DTS__ -x assembler-with-cpp \
	-I $(CURDIR)/socfpga -I $(CURDIR)/qemu -I $(KSRC)/arch/arm/boot/dts -I $(KSRC)/include

BOARD := socfpga_cyclone5_de10nano_uvdar
BLOBS := $(O)/$(BOARD).dtb $(O)/qemu-zynq-a9-uvdar.dtb \
	$(O)/qemu-virt-uvdar.dtb $(O)/qemu-vexpress-a9-uvdar.dtb
BINDINGS := $(wildcard $(CURDIR)/bindings/*.yaml)

all: $(BLOBS)

# preprocess+compile SRC into DST; dtc's stderr is collected and any line in it fails the build
define compile
	@mkdir -p $(dir $(2))
	$(CPP) $(CPP_FLAGS) -o $(2).pp $(1)
	$(DTC) $(DTC_FLAGS) $(3) -o $(2) $(2).pp 2>$(2).log || { cat $(2).log >&2; rm -f $(2); exit 1; }
	@if grep -v -E -f $(CURDIR)/upstream-warnings.txt $(2).log >&2; then \
		rm -f $(2); echo "dtc reported warnings for $(1)" >&2; exit 1; fi
endef

$(KSRC)/arch/arm/boot/dts/socfpga.dtsi:
	@echo "missing $(KSRC): run scripts/setup (scripts/setup.d/30-linux-source.sh)" >&2; exit 1

$(O)/$(BOARD).dtb: socfpga/$(BOARD).dts socfpga/socfpga_cyclone5_uvdar.dtsi $(KSRC)/arch/arm/boot/dts/socfpga.dtsi
	$(call compile,$<,$@)

$(O)/qemu-zynq-a9-uvdar.dtb: qemu/zynq-a9-uvdar.dts $(KSRC)/arch/arm/boot/dts/socfpga.dtsi
	$(call compile,$<,$@)

# Overlays: -@ is not needed, the fragments address their targets by path. The one check an
# overlay cannot pass alone is interrupts_property (the interrupt parent is the base tree's root
# property), so it is off here and run on the merged tree instead (check_merged below).
$(O)/qemu/%.dtbo: qemu/%.dtso qemu/%.dtsi $(KSRC)/arch/arm/boot/dts/socfpga.dtsi
	$(call compile,$<,$@,-Wno-interrupts_property)

$(O)/qemu/virt-base.dtb:
	@mkdir -p $(dir $@)
	$(QEMU) -M virt,dumpdtb=$@ $(QEMU_VIRT_OPTS) -nographic -nic none >/dev/null

# The upstream vexpress tree, built the way the kernel builds it (its W=0 warning set), since it
# is not ours to fix; Debian's vexpress-v2p-ca9.dtb comes from the same source.
$(O)/qemu/vexpress-base.dtb: $(KSRC)/arch/arm/boot/dts/socfpga.dtsi
	@mkdir -p $(dir $@)
	$(CPP) $(CPP_FLAGS) -o $@.pp $(KSRC)/arch/arm/boot/dts/vexpress-v2p-ca9.dts
	$(DTC) -I dts -O dtb -b 0 -q -o $@ $@.pp

# Merge, then run all of dtc's checks on the merged tree and fail on any that names one of our
# nodes (uvdar-*). The base trees' own findings are left out: a tree read back from a blob has
# plain numbers where its source had phandle references, which some checks then flag.
define check_merged
	$(DTC) -I dtb -O dtb -o /dev/null $(1) 2>$(1).log || { cat $(1).log >&2; rm -f $(1); exit 1; }
	@if grep uvdar $(1).log >&2; then rm -f $(1); echo "dtc reported warnings for our nodes in $(1)" >&2; exit 1; fi
endef

$(O)/qemu-virt-uvdar.dtb: $(O)/qemu/virt-base.dtb $(O)/qemu/uvdar-virt.dtbo
	$(FDTOVERLAY) -i $< -o $@ $(O)/qemu/uvdar-virt.dtbo
	$(call check_merged,$@)

$(O)/qemu-vexpress-a9-uvdar.dtb: $(O)/qemu/vexpress-base.dtb $(O)/qemu/uvdar-vexpress-a9.dtbo
	$(FDTOVERLAY) -i $< -o $@ $(O)/qemu/uvdar-vexpress-a9.dtbo
	$(call check_merged,$@)

# dt-schema: the bindings are checked as schemas, then every blob against them (validate.sh says
# which findings count).
validate: $(BLOBS)
	UVDAR_LAB=$(UVDAR_LAB) $(CURDIR)/validate.sh -v $(VENV) -o $(O) $(BLOBS)

clean:
	rm -rf $(O)

.PHONY: all validate clean
