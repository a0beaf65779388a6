# SPDX-License-Identifier: (GPL-2.0-only OR BSD-2-Clause)
%YAML 1.2
---
$id: http://devicetree.org/schemas/uvdar,uvdar-irq.yaml#
$schema: http://devicetree.org/meta-schemas/core.yaml#

title: UVDAR FPGA-to-HPS interrupts and register windows for user space

maintainers:
  - uvdar-hps project <uvdar-hps@users.noreply.github.com>

description: |
  Interrupt lines from the UVDAR FPGA design (and the HPS DMA-330 event lines the daemon
  uses), delivered by the uvdar_irq driver to user space as timestamped records through a
  misc character device named after the node (/dev/uvdar-irq for a node called uvdar-irq),
  together with register windows user space may mmap() uncached through the same device.

  Each interrupt line is named by interrupt-names; the names are the ABI user space looks
  lines up by. Edge and level triggers are both supported: the driver masks a level line
  after each interrupt until user space has serviced the source and re-armed the line.

  On the Cyclone V, FPGA-to-HPS interrupt f2h_irq0[n] is GIC SPI 40+n and DMA-330 irq n is
  GIC SPI 104+n.

properties:
  $nodename:
    pattern: "^uvdar-[a-z0-9-]+(@[0-9a-f]+)?$"

  compatible:
    const: uvdar,uvdar-irq

  reg:
    description: Register windows user space may map, each page aligned and a whole number of
      pages long. The device is indexed by physical address like /dev/mem, so a window is
      mapped at mmap() offset equal to its physical address.
    minItems: 1
    maxItems: 4

  reg-names:
    description: fpga is the lightweight HPS-to-FPGA bridge span holding the design's PIO
      registers, dmac the DMA-330 register frame, bram the frame block RAM behind the
      HPS-to-FPGA bridge.
    minItems: 1
    maxItems: 4
    items:
      enum: [fpga, dmac, bram]

  interrupts:
    minItems: 1
    maxItems: 32

  interrupt-names:
    description: One name per interrupt, at most 15 characters, for example frame,
      detections, replay, dma0 to dma7.
    minItems: 1
    maxItems: 32
    items:
      pattern: "^[a-z][a-z0-9-]{0,14}$"

required:
  - compatible
  - interrupts
  - interrupt-names

dependencies:
  reg-names: [reg]

additionalProperties: false

examples:
  - |
    #include <dt-bindings/interrupt-controller/arm-gic.h>

    uvdar-irq@ff200000 {
        compatible = "uvdar,uvdar-irq";
        reg = <0xff200000 0x00200000>, <0xffe01000 0x00001000>;
        reg-names = "fpga", "dmac";
        interrupts = <GIC_SPI 40 IRQ_TYPE_LEVEL_HIGH>,
                     <GIC_SPI 41 IRQ_TYPE_EDGE_RISING>,
                     <GIC_SPI 104 IRQ_TYPE_LEVEL_HIGH>;
        interrupt-names = "frame", "detections", "dma0";
    };
