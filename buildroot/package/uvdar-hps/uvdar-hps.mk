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
UVDAR_HPS_LICENSE_FILES = LICENSE-MIT LICENSE-APACHE
UVDAR_HPS_SUBDIR = crates/uvdar-hps
# Build products, the test lab, the vendored crates and Buildroot output trees are not sources.
UVDAR_HPS_OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS = \
	--exclude /target --exclude /.lab --exclude /build --exclude /vendor \
	--exclude /buildroot/output --exclude /uvdar-demo \
	--exclude '*.mcap' --exclude '/kmod/*.ko' --exclude '/kmod/*.o'

# legal-info copies a local package's tree with only Buildroot's version-control exclusions
# (RSYNC_VCS_EXCLUSIONS in pkg-generic.mk), not the ones above, so target/ and .lab/ would be
# archived as sources. This package's legal-info recipe gets the same exclusions as its build
# rsync; `private` keeps them from the prerequisites.
uvdar-hps-legal-info: private RSYNC_VCS_EXCLUSIONS += $(UVDAR_HPS_OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS)

# The daemon's user (systemd/uvdar-hps.sysusers says the same; sysusers does not run in this
# image, so Buildroot's mkusers creates them). Fixed IDs: the recordings on the data partition
# keep their owner across image updates. Group i2c owns the I2C bus nodes (60-uvdar.rules).
define UVDAR_HPS_USERS
	uvdar 900 uvdar 900 * /var/lib/uvdar - i2c UVDAR daemon
	- - i2c -1 * - - - I2C bus devices
endef

# No FPGA twin on the board (docs/architecture.md).
UVDAR_HPS_CARGO_BUILD_OPTS = --no-default-features
UVDAR_HPS_CARGO_INSTALL_OPTS = --no-default-features
# The shipped binary is built with the workspace's release profile, the one every armv7 figure
# in docs/performance.md is measured with (fat LTO, one codegen unit, opt-level 3, line tables):
# pkg-cargo.mk overrides it from BR2_OPTIMIZE_* / BR2_ENABLE_LTO / BR2_ENABLE_DEBUG through
# CARGO_PROFILE_RELEASE_* variables, which env removes again. target-cpu=cortex-a9 lets LLVM
# use NEON and all 32 D registers (the armv7 target leaves both off); this replaces Buildroot's
# own RUSTFLAGS for ARM, so its link argument is repeated here.
UVDAR_HPS_CARGO_ENV = \
	env -u CARGO_PROFILE_RELEASE_OPT_LEVEL -u CARGO_PROFILE_RELEASE_LTO \
	-u CARGO_PROFILE_RELEASE_CODEGEN_UNITS -u CARGO_PROFILE_RELEASE_DEBUG \
	CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUSTFLAGS="-Clink-arg=-Wl,--allow-multiple-definition -Ctarget-cpu=cortex-a9"

# Offline crates for a local source tree. Buildroot vendors a cargo package's dependencies as a
# post-process of its *download*; a local site is rsynced, never downloaded, so nothing is
# vendored and `cargo build --offline` would fail. vendor.sh (run once, online, whenever
# Cargo.lock changes) fills UVDAR_HPS_VENDOR_DIR with `cargo vendor` output and a copy of the
# Cargo.lock it matches; this hook points cargo at it, replacing the repository's own
# .cargo/config.toml (a developer's cross linker and qemu runner, meaningless here). The default
# lies in the repository checkout (git-ignored), where `make distclean` does not reach.
UVDAR_HPS_VENDOR_DIR ?= $(realpath $(BR2_EXTERNAL_UVDAR_PATH)/..)/vendor/crates

define UVDAR_HPS_USE_VENDORED_CRATES
	@if ! cmp -s $(@D)/Cargo.lock $(UVDAR_HPS_VENDOR_DIR).Cargo.lock; then \
		echo "uvdar-hps: $(UVDAR_HPS_VENDOR_DIR) does not match Cargo.lock;" \
			"run $(UVDAR_HPS_PKGDIR)/vendor.sh $(UVDAR_HPS_VENDOR_DIR)" >&2; \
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
