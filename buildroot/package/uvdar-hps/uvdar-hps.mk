################################################################################
#
# uvdar-hps
#
################################################################################

UVDAR_HPS_VERSION = 0.1.0
# The whole repository: the binary is one member of the Cargo workspace at its root, and the
# package also installs systemd/ and config/ from there.
UVDAR_HPS_SITE = $(BR2_EXTERNAL_UVDAR_PATH)/..
UVDAR_HPS_SITE_METHOD = local
UVDAR_HPS_LICENSE = MIT or Apache-2.0
UVDAR_HPS_SUBDIR = crates/uvdar-hps
# Build products, the test lab and Buildroot output trees are not sources.
UVDAR_HPS_OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS = \
	--exclude /target --exclude /.lab --exclude /build --exclude /buildroot/output \
	--exclude '*.mcap' --exclude '/kmod/*.ko' --exclude '/kmod/*.o'

# No FPGA twin on the board (docs/architecture.md).
UVDAR_HPS_CARGO_BUILD_OPTS = --no-default-features
UVDAR_HPS_CARGO_INSTALL_OPTS = --no-default-features
# Let LLVM use NEON and all 32 D registers (the armv7 target leaves both off); this replaces
# Buildroot's own RUSTFLAGS for ARM, so its link argument is repeated here.
UVDAR_HPS_CARGO_ENV = \
	CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUSTFLAGS="-Clink-arg=-Wl,--allow-multiple-definition -Ctarget-cpu=cortex-a9"

# Offline crates for a local source tree. Buildroot vendors a cargo package's dependencies as a
# post-process of its *download*; a local site is rsynced, never downloaded, so nothing is
# vendored and `cargo build --offline` would fail. vendor.sh (run once, online, whenever
# Cargo.lock changes) fills UVDAR_HPS_VENDOR_DIR with `cargo vendor` output and a copy of the
# Cargo.lock it matches; this hook points cargo at it, replacing the repository's own
# .cargo/config.toml (a developer's cross linker and qemu runner, meaningless here).
UVDAR_HPS_VENDOR_DIR ?= $(UVDAR_HPS_DL_DIR)/vendor

define UVDAR_HPS_USE_VENDORED_CRATES
	@if ! cmp -s $(@D)/Cargo.lock $(UVDAR_HPS_VENDOR_DIR).Cargo.lock; then \
		echo "uvdar-hps: $(UVDAR_HPS_VENDOR_DIR) does not match Cargo.lock;" \
			"run $(UVDAR_HPS_PKGDIR)vendor.sh $(UVDAR_HPS_VENDOR_DIR)" >&2; \
		exit 1; \
	fi
	mkdir -p $(@D)/.cargo
	printf '[source.crates-io]\nreplace-with = "vendored-sources"\n\n[source.vendored-sources]\ndirectory = "%s"\n' \
		'$(UVDAR_HPS_VENDOR_DIR)' >$(@D)/.cargo/config.toml
endef
UVDAR_HPS_POST_RSYNC_HOOKS += UVDAR_HPS_USE_VENDORED_CRATES

define UVDAR_HPS_INSTALL_CONFIG
	$(INSTALL) -D -m 0644 $(@D)/config/uvdar.toml $(TARGET_DIR)/etc/uvdar/uvdar.toml
endef
UVDAR_HPS_POST_INSTALL_TARGET_HOOKS += UVDAR_HPS_INSTALL_CONFIG

define UVDAR_HPS_INSTALL_INIT_SYSTEMD
	$(INSTALL) -D -m 0644 $(@D)/systemd/uvdar-hps.service \
		$(TARGET_DIR)/usr/lib/systemd/system/uvdar-hps.service
	$(INSTALL) -D -m 0644 $(@D)/systemd/uvdar-hps.sysusers \
		$(TARGET_DIR)/usr/lib/sysusers.d/uvdar-hps.conf
	$(INSTALL) -D -m 0644 $(@D)/systemd/uvdar-hps.tmpfiles \
		$(TARGET_DIR)/usr/lib/tmpfiles.d/uvdar-hps.conf
endef

$(eval $(cargo-package))
