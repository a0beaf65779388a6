################################################################################
#
# u-dma-buf
#
################################################################################

U_DMA_BUF_VERSION = 5.5.0
U_DMA_BUF_SITE = $(call github,ikwzm,udmabuf,v$(U_DMA_BUF_VERSION))
U_DMA_BUF_LICENSE = BSD-2-Clause
U_DMA_BUF_LICENSE_FILES = LICENSE
# The upstream Makefile builds u-dma-buf.o only as obj-$(CONFIG_U_DMA_BUF), a symbol no kernel
# defines; without this the module build succeeds and produces nothing.
U_DMA_BUF_MODULE_MAKE_OPTS = CONFIG_U_DMA_BUF=m

$(eval $(kernel-module))
$(eval $(generic-package))
