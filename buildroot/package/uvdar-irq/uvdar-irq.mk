################################################################################
#
# uvdar-irq
#
################################################################################

UVDAR_IRQ_VERSION = 0.1.0
UVDAR_IRQ_SITE = $(BR2_EXTERNAL_UVDAR_PATH)/../kmod
UVDAR_IRQ_SITE_METHOD = local
UVDAR_IRQ_LICENSE = GPL-2.0
UVDAR_IRQ_LICENSE_FILES = COPYING
# Leave the developer's out-of-tree build products (made against Debian's kernel) behind.
UVDAR_IRQ_OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS = \
	--exclude '*.o' --exclude '*.ko' --exclude '*.mod' --exclude '*.mod.c' \
	--exclude '.*.cmd' --exclude Module.symvers --exclude modules.order \
	--exclude test
# legal-info would copy them anyway (it uses only the version-control exclusions, see
# uvdar-hps.mk): the same exclusions for this package's legal-info recipe.
uvdar-irq-legal-info: private RSYNC_VCS_EXCLUSIONS += $(UVDAR_IRQ_OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS)

$(eval $(kernel-module))
$(eval $(generic-package))
