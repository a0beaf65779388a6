# SPDX-License-Identifier: GPL-2.0
#
# Out-of-tree build of uvdar_irq.ko against Debian's armmp headers.
#   make -C kmod                  build (W=1; pass C=1 for sparse)
#   make -C kmod clean
#   make -C kmod KLAB=../.lab/kernel-6.12   another kernel lab (kernel-rt, kernel-6.12)
# KDIR, MODPOST and UVDAR_LAB can be overridden; MODPOST defaults to the armhf
# modpost wrapper that scripts/setup.d/20-kernel.sh writes (Debian's amd64
# modpost mis-sizes struct of_device_id for ARM, see qemu-lab.md section 2).

REPO ?= $(abspath $(CURDIR)/..)
UVDAR_LAB ?= $(REPO)/.lab
# KLAB: the kernel lab to build for ($(UVDAR_LAB)/kernel: Debian 12 armmp; kernel-rt and
# kernel-6.12 from scripts/setup.d/21-kernels-more.sh). Its kmake.conf, if any, sets KREL,
# KDIR, MODPOST and KCC (the compiler, when the headers name one the host lacks).
KLAB ?= $(UVDAR_LAB)/kernel
-include $(KLAB)/kmake.conf
KREL ?= $(shell cat $(KLAB)/release 2>/dev/null)
KDIR ?= /usr/src/linux-headers-$(KREL)
MODPOST ?= $(UVDAR_LAB)/kernel/modpost-armhf
ARCH ?= arm
CROSS_COMPILE ?= arm-linux-gnueabihf-
W ?= 1

KMAKE = $(MAKE) -C $(KDIR) M=$(CURDIR) ARCH=$(ARCH) \
	CROSS_COMPILE=$(CROSS_COMPILE) MODPOST=$(MODPOST) W=$(W) $(if $(KCC),CC=$(KCC))

all: modules

modules:
	$(KMAKE) modules

clean:
	$(KMAKE) clean

.PHONY: all modules clean
