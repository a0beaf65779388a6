# SPDX-License-Identifier: (GPL-2.0-only OR BSD-2-Clause)
%YAML 1.2
---
$id: http://devicetree.org/schemas/ikwzm,u-dma-buf.yaml#
$schema: http://devicetree.org/meta-schemas/core.yaml#

title: u-dma-buf user-space mappable DMA buffer

maintainers:
  - uvdar-hps project <uvdar-hps@users.noreply.github.com>

description: |
  u-dma-buf (out-of-tree module u-dma-buf.ko, https://github.com/ikwzm/udmabuf) allocates one
  physically contiguous DMA buffer per node and exposes it as /dev/<device-name>, with its
  physical address, size and cache-sync controls under /sys/class/u-dma-buf/<device-name>/.
  Upstream ships no binding; this one states the properties of its v5 driver that the UVDAR
  board tree uses, so dt-validate checks them. The node is a software construct: it has no
  registers, hence no reg and no unit address.

properties:
  $nodename:
    pattern: "^udmabuf(-[a-z0-9]+)*$"

  compatible:
    const: ikwzm,u-dma-buf

  size:
    description: Buffer size in bytes. The driver also reads a two-cell (64-bit) size; this
      binding keeps to one cell, which every 32-bit board needs.
    $ref: /schemas/types.yaml#/definitions/uint32

  device-name:
    description: Name of the device file and the sysfs directory (default udmabuf<minor>).
    $ref: /schemas/types.yaml#/definitions/string

  minor-number:
    description: Character device minor number.
    $ref: /schemas/types.yaml#/definitions/uint32
    maximum: 255

  memory-region:
    description: A reserved-memory node with compatible "shared-dma-pool" and reusable (a CMA
      area) to allocate from; without it the kernel's default CMA area is used.
    maxItems: 1

  dma-mask:
    description: Number of address bits the DMA masters can drive.
    $ref: /schemas/types.yaml#/definitions/uint32
    minimum: 12
    maximum: 64

  dma-coherent: true

  sync-mode:
    description: Mapping used for O_SYNC opens (1 uncached, 2 write-combined, 3 DMA coherent).
    $ref: /schemas/types.yaml#/definitions/uint32
    enum: [1, 2, 3]

  sync-always:
    description: Apply sync-mode to every open, with or without O_SYNC.
    type: boolean

  sync-direction:
    description: Direction of the manual cache sync (0 bidirectional, 1 to device, 2 from device).
    $ref: /schemas/types.yaml#/definitions/uint32
    enum: [0, 1, 2]

  sync-offset:
    description: Start of the manual cache sync range in bytes.
    $ref: /schemas/types.yaml#/definitions/uint32

  sync-size:
    description: Length of the manual cache sync range in bytes.
    $ref: /schemas/types.yaml#/definitions/uint32

required:
  - compatible
  - size

additionalProperties: false

examples:
  - |
    reserved-memory {
        #address-cells = <1>;
        #size-cells = <1>;
        ranges;

        frame_pool: frame-pool@30000000 {
            compatible = "shared-dma-pool";
            reg = <0x30000000 0x02000000>;
            reusable;
        };
    };

    udmabuf-frames {
        compatible = "ikwzm,u-dma-buf";
        device-name = "udmabuf0";
        minor-number = <0>;
        size = <0x02000000>;
        memory-region = <&frame_pool>;
        dma-mask = <32>;
        sync-mode = <1>;
    };
