#!/usr/bin/env python3
# SPDX-License-Identifier: MIT OR Apache-2.0
"""Static checks of the UVDAR BR2_EXTERNAL tree, for what Buildroot itself does not check.

Buildroot's own make, check-package and scripts run on the tree in scripts/test.d/55 (with a
Buildroot snapshot); this script needs no Buildroot and checks what Buildroot cannot:

  kconfig   every Config.in parses with kconfiglib without warnings, references only the
            Buildroot symbols we expect to exist, and the defconfig's package symbols can
            really be set (their dependencies are met by the defconfig)
  packages  package/<name>/ has <name>.mk and Config.in, the banner, BR2_PACKAGE_<NAME>, all
            variables prefixed <NAME>_ with a known suffix, infrastructures in the right order
  defconfig line syntax, no duplicates, external paths exist, one .dts built once, the device
            tree and boot files named consistently across defconfig, boot.cmd and genimage.cfg
  genimage  the SD card layout: MBR, a 0xA2 preloader partition among the four primaries
            holding the U-Boot image the defconfig builds, a bootable FAT boot partition
  users     UVDAR_HPS_USERS creates every user and group that the unit, tmpfiles, udev rules
            and sysusers name, with the IDs sysusers gives
  licences  every package names its licence files; a local package's exist and match its
            .hash; a local package's legal-info gets its rsync exclusions
  hashes    BR2_DOWNLOAD_FORCE_CHECK_HASHES=y, a .hash for every package, a sha256 for the
            custom kernel version in BR2_GLOBAL_PATCH_DIR/linux/linux.hash
  time      chrony instead of timesyncd, one server line in the overlay's chrony.conf
  profile   the workspace's release profile is the measured one (fat LTO, one codegen unit,
            opt-level 3) and uvdar-hps.mk removes pkg-cargo.mk's overrides of it

Prints one `ok:`/`FAIL:` line per check and `N passed, M failed`; exits 1 on any failure.
usage: check-external.py [BR2_EXTERNAL_DIR]   (default: the directory above this script)
"""

import os
import re
import sys

BANNER = "#" * 80

# Buildroot symbols our Config.in files may use without defining them.
KNOWN_BR2_SYMBOLS = {
    "BR2_LINUX_KERNEL",
    "BR2_PACKAGE_HOST_RUSTC_TARGET_ARCH_SUPPORTS",
    "BR2_PACKAGE_HOST_RUSTC",
}

# Variable suffixes of the generic, kernel-module and cargo infrastructures that we use.
KNOWN_SUFFIXES = {
    "VERSION", "SITE", "SITE_METHOD", "SOURCE", "LICENSE", "LICENSE_FILES", "SUBDIR",
    "DEPENDENCIES", "MODULE_MAKE_OPTS", "MODULE_SUBDIRS", "CARGO_ENV", "CARGO_BUILD_OPTS",
    "CARGO_INSTALL_OPTS", "OVERRIDE_SRCDIR_RSYNC_EXCLUSIONS", "POST_RSYNC_HOOKS",
    "POST_INSTALL_TARGET_HOOKS", "INSTALL_INIT_SYSTEMD", "VENDOR_DIR", "USERS",
}


class Report:
    """Collects check results and prints them as they come."""

    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, name, problems):
        """Record one check: `problems` is a list of strings, empty when the check passed."""
        if problems:
            self.failed += 1
            print(f"FAIL: {name}")
            for p in problems:
                print(f"      {p}")
        else:
            self.passed += 1
            print(f"ok:   {name}")


def pkg_upper(name):
    """Buildroot's package variable prefix: upper case, '-' and '.' become '_'."""
    return re.sub(r"[-.]", "_", name).upper()


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def external_name(ext):
    m = re.search(r"^name:\s*([A-Za-z0-9_]+)\s*$", read(os.path.join(ext, "external.desc")), re.M)
    return m.group(1) if m else None


# ---------------------------------------------------------------------------------------------
# packages


def check_package(ext, name):
    problems = []
    pdir = os.path.join(ext, "package", name)
    up = pkg_upper(name)
    mk_path = os.path.join(pdir, f"{name}.mk")
    cfg_path = os.path.join(pdir, "Config.in")
    for p in (mk_path, cfg_path):
        if not os.path.isfile(p):
            problems.append(f"missing {os.path.relpath(p, ext)}")
    if problems:
        return problems
    mk = read(mk_path)
    lines = mk.splitlines()
    want = [BANNER, "#", f"# {name}", "#", BANNER]
    if lines[:5] != want:
        problems.append(f"{name}.mk: banner must be 80 '#', '#', '# {name}', '#', 80 '#'")
    defines = set(re.findall(r"^define\s+([A-Z0-9_]+)\s*$", mk, re.M))
    for d in defines:
        if not d.startswith(up + "_"):
            problems.append(f"{name}.mk: define {d} does not start with {up}_")
    for var in re.findall(r"^([A-Za-z0-9_]+)\s*(?:\+=|\?=|:=|=)", mk, re.M):
        if not var.startswith(up + "_"):
            problems.append(f"{name}.mk: variable {var} does not start with {up}_")
            continue
        suffix = var[len(up) + 1:]
        if suffix not in KNOWN_SUFFIXES and var not in defines:
            problems.append(f"{name}.mk: unknown variable {var} (typo?)")
    for hook_list in re.findall(r"^[A-Z0-9_]+_HOOKS\s*\+=\s*(.+)$", mk, re.M):
        for hook in hook_list.split():
            if hook not in defines:
                problems.append(f"{name}.mk: hook {hook} is not defined")
    evals = re.findall(r"^\$\(eval \$\(([a-z-]+)\)\)\s*$", mk, re.M)
    if not evals or mk.rstrip().splitlines()[-1] != f"$(eval $({evals[-1]}))":
        problems.append(f"{name}.mk: must end with its $(eval $(<infra>)) line(s)")
    if "kernel-module" in evals and evals != ["kernel-module", "generic-package"]:
        problems.append(f"{name}.mk: kernel-module must be followed by generic-package, got {evals}")
    if "cargo-package" in evals and evals != ["cargo-package"]:
        problems.append(f"{name}.mk: cargo-package must be the only infrastructure, got {evals}")
    for field in ("VERSION", "SITE", "LICENSE"):
        if not re.search(rf"^{up}_{field}\s*=", mk, re.M):
            problems.append(f"{name}.mk: {up}_{field} is not set")
    cfg = read(cfg_path)
    if not re.search(rf"^config BR2_PACKAGE_{up}\s*$", cfg, re.M):
        problems.append(f"Config.in: must define BR2_PACKAGE_{up}")
    if "needs a Linux kernel to be built" in cfg and "kernel-module" not in evals:
        problems.append(f"{name}.mk: Config.in says kernel module, but no $(eval $(kernel-module))")
    if "kernel-module" in evals:
        if "depends on BR2_LINUX_KERNEL" not in cfg:
            problems.append("Config.in: a kernel module must depend on BR2_LINUX_KERNEL")
        if not re.search(r'^comment ".*needs a Linux kernel to be built"', cfg, re.M):
            problems.append('Config.in: needs the `comment "... needs a Linux kernel to be built"`')
    if "cargo-package" in evals:
        for line in ("depends on BR2_PACKAGE_HOST_RUSTC_TARGET_ARCH_SUPPORTS",
                     "select BR2_PACKAGE_HOST_RUSTC"):
            if line not in cfg:
                problems.append(f"Config.in: a cargo package needs `{line}`")
    for ln, text in enumerate(cfg.splitlines(), 1):
        if text.startswith("\t  ") and len(text.expandtabs()) > 72:
            problems.append(f"Config.in:{ln}: help text wider than 72 columns")
    return problems


# ---------------------------------------------------------------------------------------------
# kconfig


def check_kconfig(ext, name, defconfig):
    """Parse the tree with kconfiglib, then apply the defconfig's settings for our symbols."""
    try:
        import kconfiglib
    except ImportError:
        return ["kconfiglib is not installed (scripts/setup.d/35-dtschema.sh)"]
    problems = []
    os.environ[f"BR2_EXTERNAL_{name}_PATH"] = ext
    # A top file that defines the Buildroot symbols we rely on, then sources our tree, the way
    # Buildroot's own Config.in sources each external's Config.in.
    stub = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"uvdar-kconfig-{os.getpid()}")
    with open(stub, "w", encoding="utf-8") as f:
        for sym in sorted(KNOWN_BR2_SYMBOLS):
            f.write(f"config {sym}\n\tbool \"{sym}\"\n\n")
        f.write(f'source "$BR2_EXTERNAL_{name}_PATH/Config.in"\n')
    try:
        kconf = kconfiglib.Kconfig(stub, warn_to_stderr=False)
    except kconfiglib.KconfigError as e:
        return [f"kconfiglib: {e}"]
    finally:
        os.unlink(stub)
    problems += [f"kconfiglib: {w}" for w in kconf.warnings]
    ours = {s.name for s in kconf.unique_defined_syms} - KNOWN_BR2_SYMBOLS
    referenced = set()
    for sym in kconf.unique_defined_syms:
        for node in sym.nodes:
            for dep in kconfiglib.expr_items(node.dep):
                if isinstance(dep, kconfiglib.Symbol) and not dep.is_constant:
                    referenced.add(dep.name)
        for target, _ in sym.selects:
            referenced.add(target.name)
    for sym in sorted(referenced - ours - KNOWN_BR2_SYMBOLS):
        problems.append(f"Config.in references {sym}, which neither we nor Buildroot define")
    # The defconfig's values for our symbols must stick once their dependencies are met.
    for sym in KNOWN_BR2_SYMBOLS - {"BR2_PACKAGE_HOST_RUSTC"}:
        kconf.syms[sym].set_value(2)
    for key, value in defconfig.items():
        if key in ours:
            kconf.syms[key].set_value(value)
            if kconf.syms[key].str_value != value:
                problems.append(f"{key}={value} does not stick (got {kconf.syms[key].str_value!r})")
    for key in sorted(ours):
        if key.startswith("BR2_PACKAGE_") and key not in defconfig:
            problems.append(f"defconfig does not enable {key}")
    # Without a kernel the kernel-module packages must disappear.
    kconf.syms["BR2_LINUX_KERNEL"].set_value(0)
    for key in ("BR2_PACKAGE_UVDAR_IRQ", "BR2_PACKAGE_U_DMA_BUF"):
        if key in kconf.syms and kconf.syms[key].str_value != "n":
            problems.append(f"{key} stays enabled without BR2_LINUX_KERNEL")
    return problems


# ---------------------------------------------------------------------------------------------
# defconfig and the board files that must agree with it


def parse_defconfig(path):
    """Returns ({symbol: value-without-quotes}, problems)."""
    values, problems = {}, []
    for ln, line in enumerate(read(path).splitlines(), 1):
        if not line.strip() or re.match(r"^# BR2_[A-Za-z0-9_]+ is not set$", line):
            continue
        if line.startswith("#"):
            continue
        m = re.match(r'^(BR2_[A-Za-z0-9_]+)=(y|[0-9]+|"[^"]*")$', line)
        if not m:
            problems.append(f"defconfig:{ln}: not a `BR2_X=y|N|\"...\"` line: {line}")
            continue
        key, value = m.group(1), m.group(2).strip('"')
        if key in values:
            problems.append(f"defconfig:{ln}: {key} set twice")
        values[key] = value
    return values, problems


def expand(ext, name, value):
    return value.replace(f"$(BR2_EXTERNAL_{name}_PATH)", ext)


def board_dts(ext, name, defconfig):
    """The .dts names Buildroot builds from BR2_LINUX_KERNEL_CUSTOM_DTS_DIR (without suffix)."""
    d = expand(ext, name, defconfig.get("BR2_LINUX_KERNEL_CUSTOM_DTS_DIR", ""))
    if not os.path.isdir(d):
        return []
    return sorted(f[:-4] for f in os.listdir(d) if f.endswith(".dts"))


def check_defconfig(ext, name, defconfig):
    problems = []
    for key, value in defconfig.items():
        if "$(BR2_EXTERNAL_" in value:
            if f"$(BR2_EXTERNAL_{name}_PATH)" not in value:
                problems.append(f"{key}: refers to another external tree: {value}")
                continue
            for path in expand(ext, name, value).split():
                if not os.path.exists(path):
                    problems.append(f"{key}: {path} does not exist")
    for key in ("BR2_INIT_SYSTEMD", "BR2_TOOLCHAIN_BUILDROOT_GLIBC", "BR2_cortex_a9",
                "BR2_ARM_ENABLE_NEON", "BR2_ARM_FPU_NEON", "BR2_TARGET_ROOTFS_EXT2_4",
                "BR2_LINUX_KERNEL_DTS_SUPPORT", "BR2_TARGET_UBOOT"):
        if defconfig.get(key) != "y":
            problems.append(f"{key}=y is required for this board")
    dts_dir = expand(ext, name, defconfig.get("BR2_LINUX_KERNEL_CUSTOM_DTS_DIR", ""))
    if "BR2_LINUX_KERNEL_INTREE_DTS_NAME" in defconfig:
        problems.append("BR2_LINUX_KERNEL_INTREE_DTS_NAME names a .dts that "
                        "BR2_LINUX_KERNEL_CUSTOM_DTS_DIR already builds (listed twice)")
    if len(board_dts(ext, name, defconfig)) != 1:
        problems.append(f"BR2_LINUX_KERNEL_CUSTOM_DTS_DIR ({dts_dir}) must hold exactly one .dts")
    elif set(os.listdir(dts_dir)) - {f for f in os.listdir(dts_dir) if f.endswith((".dts", ".dtsi"))}:
        problems.append(f"{dts_dir} holds more than .dts/.dtsi files; Buildroot copies all of "
                        "it over the kernel's arch/arm/boot/dts")
    return problems


def parse_genimage(text):
    """A small parser for genimage's libconfuse syntax: nested `name [title] { key = value }`.

    Returns a list of (path, key, value) for every assignment and a list of section paths."""
    text = re.sub(r"#[^\n]*", "", text)
    tokens = re.findall(r'"[^"]*"|[{}=,]|[^\s{}=,"]+', text)
    path, assigns, sections, i = [], [], [], 0
    while i < len(tokens):
        tok = tokens[i]
        if tok == "}":
            path.pop()
            i += 1
        elif i + 1 < len(tokens) and tokens[i + 1] == "=":
            key, i = tok, i + 2
            if tokens[i] == "{":
                values, i = [], i + 1
                while tokens[i] != "}":
                    if tokens[i] != ",":
                        values.append(tokens[i].strip('"'))
                    i += 1
                assigns.append((tuple(path), key, values))
            else:
                assigns.append((tuple(path), key, tokens[i].strip('"')))
            i += 1
        elif i + 1 < len(tokens) and tokens[i + 1] == "{":
            path.append(tok)
            sections.append(tuple(path))
            i += 2
        elif i + 2 < len(tokens) and tokens[i + 2] == "{":
            path.append(f"{tok} {tokens[i + 1].strip(chr(34))}")
            sections.append(tuple(path))
            i += 3
        else:
            raise ValueError(f"genimage.cfg: unexpected token {tok!r}")
    if path:
        raise ValueError("genimage.cfg: unbalanced braces")
    return assigns, sections


def check_genimage(ext, defconfig):
    problems = []
    board = os.path.join(ext, "board", "de10nano")
    try:
        assigns, sections = parse_genimage(read(os.path.join(board, "genimage.cfg")))
    except ValueError as e:
        return [str(e)]

    def get(path, key):
        return next((v for p, k, v in assigns if p == path and k == key), None)

    card = ("image sdcard.img",)
    parts = [s for s in sections if len(s) == 2 and s[0] == card[0] and s[1].startswith("partition ")]
    if get(card + ("hdimage",), "partition-table-type") != "mbr":
        problems.append("sdcard.img: the boot ROM reads an MBR: partition-table-type = \"mbr\"")
    if len(parts) > 4:
        problems.append("sdcard.img: more than 4 partitions (MBR primaries only)")
    types = [get(p, "partition-type") for p in parts]
    pre = [p for p, t in zip(parts, types) if t and int(t, 16) == 0xA2]
    if len(pre) != 1:
        problems.append(f"sdcard.img: need exactly one 0xA2 preloader partition, found {len(pre)}")
    elif get(pre[0], "image") != defconfig.get("BR2_TARGET_UBOOT_FORMAT_CUSTOM_NAME"):
        problems.append("0xA2 partition must hold BR2_TARGET_UBOOT_FORMAT_CUSTOM_NAME "
                        f"({defconfig.get('BR2_TARGET_UBOOT_FORMAT_CUSTOM_NAME')})")
    boot = [p for p, t in zip(parts, types) if t and int(t, 16) == 0x0C]
    if len(boot) != 1 or get(boot[0], "bootable") != "true" or get(boot[0], "image") != "boot.vfat":
        problems.append("sdcard.img: need one bootable 0x0C partition holding boot.vfat")
    files = get(("image boot.vfat", "vfat"), "files") or []
    dtb = "".join(board_dts(ext, external_name(ext) or "UVDAR", defconfig)[:1]) + ".dtb"
    for need in ("zImage", dtb, "boot.scr", "uvdar.rbf"):
        if need not in files:
            problems.append(f"boot.vfat: {need} missing from files")
    # boot.cmd must agree: the DTB name, the bitstream name and the partition numbers.
    cmd = read(os.path.join(board, "boot.cmd"))
    names = [s[1][len("partition "):] for s in parts]
    if f"setenv uvdar_fdt {dtb}" not in cmd:
        problems.append(f"boot.cmd: uvdar_fdt is not {dtb}")
    if "setenv uvdar_rbf uvdar.rbf" not in cmd:
        problems.append("boot.cmd: uvdar_rbf is not uvdar.rbf")
    if "boot" in names and f"setenv uvdar_part {names.index('boot') + 1}" not in cmd:
        problems.append(f"boot.cmd: uvdar_part is not {names.index('boot') + 1}")
    if "rootfs" in names and f"root=/dev/mmcblk0p{names.index('rootfs') + 1} " not in cmd:
        problems.append(f"boot.cmd: root= is not /dev/mmcblk0p{names.index('rootfs') + 1}")
    label = get(("image data.ext4", "ext4"), "label")
    mount = read(os.path.join(board, "rootfs-overlay", "etc", "systemd", "system", "var-lib-uvdar.mount"))
    if not label or f"What=/dev/disk/by-label/{label}" not in mount:
        problems.append(f"var-lib-uvdar.mount does not mount the data label {label!r}")
    return problems


# ---------------------------------------------------------------------------------------------
# what the image needs that Buildroot does not check: users, licences, hashes, profile


def mk_value(mk, var):
    """The value of `VAR = ...` in a package makefile, backslash continuations joined."""
    m = re.search(rf"^{var}\s*\+?=\s*((?:.*\\\n)*.*)$", mk, re.M)
    return re.sub(r"\\\n\s*", " ", m.group(1)).strip() if m else None


def mk_define(mk, name):
    m = re.search(rf"^define {name}\s*\n(.*?)^endef", mk, re.M | re.S)
    return m.group(1) if m else None


def check_users(ext):
    """UVDAR_HPS_USERS creates every user and group the image's files name, as sysusers says."""
    repo = os.path.dirname(ext)
    problems = []
    table = mk_define(read(os.path.join(ext, "package", "uvdar-hps", "uvdar-hps.mk")), "UVDAR_HPS_USERS")
    if table is None:
        return ["uvdar-hps.mk: no UVDAR_HPS_USERS (sysusers does not run in the image)"]
    users, groups, members = {}, {"root"}, set()
    for line in table.splitlines():
        f = line.split()
        if not f or f[0].startswith("#"):
            continue
        if len(f) < 8:
            problems.append(f"UVDAR_HPS_USERS: fewer than 8 fields: {line.strip()}")
            continue
        groups.add(f[2])
        if f[0] != "-":
            users[f[0]] = (f[1], f[2], f[3])
            for g in f[7].split(",") if f[7] != "-" else []:
                groups.add(g)
                members.add((f[0], g))
    sysusers = read(os.path.join(repo, "systemd", "uvdar-hps.sysusers"))
    for kind, name, ident in re.findall(r"^([ugm])\s+(\S+)\s+(\S+)", sysusers, re.M):
        if kind == "u":
            uid = ident.split(":")[0]
            if name not in users or (uid != "-" and users[name][0] != uid):
                problems.append(f"sysusers user {name} ({ident}) is not in UVDAR_HPS_USERS as such")
        elif kind == "g" and (name not in groups or
                              (ident != "-" and any(u[1] == name and u[2] != ident for u in users.values()))):
            problems.append(f"sysusers group {name} ({ident}) is not in UVDAR_HPS_USERS as such")
        elif kind == "m" and (name, ident) not in members:
            problems.append(f"sysusers puts {name} in {ident}; UVDAR_HPS_USERS does not")
    named = []
    unit = read(os.path.join(repo, "systemd", "uvdar-hps.service"))
    named += [("user", u, "uvdar-hps.service") for u in re.findall(r"^User=(\S+)", unit, re.M)]
    named += [("group", g, "uvdar-hps.service") for g in re.findall(r"^Group=(\S+)", unit, re.M)]
    for line in read(os.path.join(repo, "systemd", "uvdar-hps.tmpfiles")).splitlines():
        f = line.split()
        if len(f) >= 5 and not f[0].startswith("#"):
            named += [("user", f[3], "uvdar-hps.tmpfiles"), ("group", f[4], "uvdar-hps.tmpfiles")]
    rules = os.path.join(ext, "board", "de10nano", "rootfs-overlay", "etc", "udev", "rules.d")
    for r in sorted(os.listdir(rules)):
        named += [("group", g, r) for g in re.findall(r'GROUP="([^"]+)"', read(os.path.join(rules, r)))]
    for kind, who, where in named:
        if who in ("-", "root"):
            continue
        if (kind == "user" and who not in users) or (kind == "group" and who not in groups):
            problems.append(f"{where} names {kind} {who}, which UVDAR_HPS_USERS does not create")
    return problems


def sha256(path):
    import hashlib
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def hash_lines(path):
    """{file: sha256} of a Buildroot .hash file (missing file: {})."""
    if not os.path.isfile(path):
        return {}
    out = {}
    for line in read(path).splitlines():
        f = line.split()
        if len(f) == 3 and f[0] == "sha256":
            out[f[2]] = f[1]
    return out


def check_licences_and_hashes(ext, name, defconfig):
    problems = []
    if defconfig.get("BR2_DOWNLOAD_FORCE_CHECK_HASHES") != "y":
        problems.append("defconfig: BR2_DOWNLOAD_FORCE_CHECK_HASHES=y is not set")
    for pkg in sorted(os.listdir(os.path.join(ext, "package"))):
        up = pkg_upper(pkg)
        pdir = os.path.join(ext, "package", pkg)
        mk = read(os.path.join(pdir, f"{pkg}.mk"))
        hashes = hash_lines(os.path.join(pdir, f"{pkg}.hash"))
        if not os.path.isfile(os.path.join(pdir, f"{pkg}.hash")):
            problems.append(f"{pkg}: no {pkg}.hash (Buildroot then checks nothing)")
        files = (mk_value(mk, f"{up}_LICENSE_FILES") or "").split()
        if not files:
            problems.append(f"{pkg}: {up}_LICENSE_FILES is empty (legal-info cannot save it)")
        if mk_value(mk, f"{up}_SITE_METHOD") == "local":
            site = (mk_value(mk, f"{up}_SITE") or "").replace(f"$(BR2_EXTERNAL_{name}_PATH)", ext)
            for f in files:
                path = os.path.join(site, f)
                if not os.path.isfile(path):
                    problems.append(f"{pkg}: licence file {f} does not exist in {site}")
                elif hashes.get(f) != sha256(path):
                    problems.append(f"{pkg}: {pkg}.hash has no or a wrong sha256 for {f}")
            if "legal-info: private RSYNC_VCS_EXCLUSIONS +=" not in mk:
                problems.append(f"{pkg}: local package without its exclusions for legal-info")
    version = defconfig.get("BR2_LINUX_KERNEL_CUSTOM_VERSION_VALUE")
    if version:
        patch_dir = expand(ext, name, defconfig.get("BR2_GLOBAL_PATCH_DIR", ""))
        kh = hash_lines(os.path.join(patch_dir, "linux", "linux.hash")) if patch_dir else {}
        if not re.fullmatch(r"[0-9a-f]{64}", kh.get(f"linux-{version}.tar.xz", "")):
            problems.append(f"no sha256 for linux-{version}.tar.xz in BR2_GLOBAL_PATCH_DIR/linux/linux.hash")
    return problems


def check_time(ext, defconfig):
    """chrony in the image, pointed at one NTP server (the flight computer, set by the user)."""
    problems = []
    if defconfig.get("BR2_PACKAGE_CHRONY") != "y":
        problems.append("defconfig: BR2_PACKAGE_CHRONY=y is not set (ROS stamps are wall-clock)")
    if defconfig.get("BR2_PACKAGE_SYSTEMD_TIMESYNCD", "y") != "n" and \
            "# BR2_PACKAGE_SYSTEMD_TIMESYNCD is not set" not in read(
                os.path.join(ext, "configs", "de10nano_uvdar_defconfig")):
        problems.append("defconfig: systemd-timesyncd stays on beside chrony")
    conf = os.path.join(ext, "board", "de10nano", "rootfs-overlay", "etc", "chrony.conf")
    if not os.path.isfile(conf):
        return problems + ["rootfs-overlay/etc/chrony.conf is missing"]
    servers = re.findall(r"^(?:server|pool)\s+\S+", read(conf), re.M)
    if len(servers) != 1:
        problems.append(f"chrony.conf: want one server line (the flight computer), found {len(servers)}")
    return problems


def check_profile(ext):
    """The shipped binary uses the workspace's release profile (the measured one)."""
    problems = []
    import tomllib
    with open(os.path.join(os.path.dirname(ext), "Cargo.toml"), "rb") as f:
        release = tomllib.load(f).get("profile", {}).get("release", {})
    want = {"lto": "fat", "codegen-units": 1, "opt-level": 3}
    for key, value in want.items():
        if release.get(key) != value:
            problems.append(f"Cargo.toml [profile.release] {key} = {release.get(key)!r}, want {value!r}")
    env = mk_value(read(os.path.join(ext, "package", "uvdar-hps", "uvdar-hps.mk")), "UVDAR_HPS_CARGO_ENV") or ""
    for var in ("OPT_LEVEL", "LTO", "CODEGEN_UNITS", "DEBUG"):
        if f"-u CARGO_PROFILE_RELEASE_{var}" not in env:
            problems.append(f"UVDAR_HPS_CARGO_ENV keeps pkg-cargo.mk's CARGO_PROFILE_RELEASE_{var}")
    if "-Ctarget-cpu=cortex-a9" not in env:
        problems.append("UVDAR_HPS_CARGO_ENV: RUSTFLAGS without -Ctarget-cpu=cortex-a9")
    return problems


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    ext = os.path.abspath(argv[1] if len(argv) > 1 else os.path.join(here, ".."))
    report = Report()
    name = external_name(ext)
    report.check("external.desc names the tree", [] if name else ["no `name:` line"])
    if not name:
        name = "UVDAR"
    defconfig, problems = parse_defconfig(os.path.join(ext, "configs", "de10nano_uvdar_defconfig"))
    report.check("defconfig syntax", problems)
    report.check("defconfig paths and board options", check_defconfig(ext, name, defconfig))
    for pkg in sorted(os.listdir(os.path.join(ext, "package"))):
        report.check(f"package {pkg}", check_package(ext, pkg))
    report.check("kconfig (kconfiglib)", check_kconfig(ext, name, defconfig))
    report.check("genimage.cfg and boot.cmd agree with the defconfig", check_genimage(ext, defconfig))
    report.check("users: UVDAR_HPS_USERS creates what the unit, tmpfiles, udev and sysusers name",
                 check_users(ext))
    report.check("licence files and hashes", check_licences_and_hashes(ext, name, defconfig))
    report.check("uvdar-hps ships the workspace release profile", check_profile(ext))
    report.check("time: chrony with one server (the flight computer)", check_time(ext, defconfig))
    print(f"{report.passed} passed, {report.failed} failed")
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
