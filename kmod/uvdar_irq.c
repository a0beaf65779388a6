// SPDX-License-Identifier: GPL-2.0
/*
 * uvdar_irq - FPGA-to-HPS interrupts and register windows for the UVDAR daemon
 *
 * One platform device per device-tree node. Each interrupt line listed in
 * interrupt-names becomes a source of timestamped records; every opener of the
 * misc device gets its own queue of them. Level-triggered lines are masked by
 * the handler until user space re-arms them, or until the last opener closes the
 * device (docs/adr/0001). The node's reg entries are register windows that
 * openers may mmap() uncached; the driver claims them (request_mem_region), so
 * /dev/mem and other drivers cannot map them while it is bound.
 *
 * Lifetime: the state lives in a kref-counted struct uvdar_irq_dev that each
 * open file holds, so a file may outlive an unbind; after it the file reports
 * EPOLLHUP | EPOLLERR, drains what is queued, then read() gives -ENODEV.
 */

#include <linux/compat.h>
#include <linux/fs.h>
#include <linux/interrupt.h>
#include <linux/irq.h>
#include <linux/kfifo.h>
#include <linux/kref.h>
#include <linux/miscdevice.h>
#include <linux/mm.h>
#include <linux/module.h>
#include <linux/mod_devicetable.h>
#include <linux/nospec.h>
#include <linux/of.h>
#include <linux/platform_device.h>
#include <linux/poll.h>
#include <linux/slab.h>
#include <linux/string.h>
#include <linux/timekeeping.h>
#include <linux/uaccess.h>
#include <linux/wait.h>

#include "uvdar_irq.h"

static unsigned int queue_len = 1024;
module_param(queue_len, uint, 0444);
MODULE_PARM_DESC(queue_len, "records per opener queue (rounded up to a power of two)");

/**
 * struct uvdar_irq_line - one interrupt line
 * @udev: the device the line belongs to
 * @irq: Linux interrupt number
 * @index: position in interrupt-names
 * @level: the line is level-triggered (masked by the handler)
 * @enabled: user space wants the line enabled; protected by udev->ctl_lock
 * @masked: the handler masked the line; protected by udev->lock
 * @seqno: last sequence number issued; protected by udev->lock
 * @masks: times the handler masked the line; protected by udev->lock
 * @name: the line's name from interrupt-names
 */
struct uvdar_irq_line {
	struct uvdar_irq_dev *udev;
	int irq;
	u32 index;
	bool level;
	bool enabled;
	bool masked;
	u32 seqno;
	u64 masks;
	char name[UVDAR_IRQ_NAME_LEN];
};

/**
 * struct uvdar_irq_window - one mmap()able register window
 * @phys: physical base address (page aligned)
 * @size: size in bytes (page aligned)
 * @offset: mmap() offset at which the window starts (its physical address)
 * @name: the window's name from reg-names
 */
struct uvdar_irq_window {
	phys_addr_t phys;
	resource_size_t size;
	u64 offset;
	char name[UVDAR_IRQ_NAME_LEN];
};

/**
 * struct uvdar_irq_dev - state shared by the handlers and all open files
 * @ref: one reference for the bound device, one per open file
 * @misc: the character device
 * @lock: protects @readers, @gone and each line's @masked, @seqno, @masks
 * @ctl_lock: serialises enable/disable against each other, against unbind, and
 *	the last release's re-arm against new openers
 * @wait: woken when records are queued and when the device goes away
 * @readers: the open files' queues
 * @gone: the device was unbound; no interrupt is requested any more
 * @num_lines: number of entries of @lines
 * @num_windows: number of entries of @windows
 * @windows: the register windows
 * @lines: the interrupt lines
 */
struct uvdar_irq_dev {
	struct kref ref;
	struct miscdevice misc;
	spinlock_t lock; /* see @lock above */
	struct mutex ctl_lock; /* see @ctl_lock above */
	wait_queue_head_t wait;
	struct list_head readers;
	bool gone;
	u32 num_lines;
	u32 num_windows;
	struct uvdar_irq_window windows[UVDAR_IRQ_MAX_WINDOWS];
	struct uvdar_irq_line lines[];
};

/**
 * struct uvdar_irq_reader - one open file
 * @udev: the device, referenced
 * @node: entry in udev->readers
 * @fifo: queued records; written by the handlers, read by read(), under udev->lock
 * @overflow: records were dropped since the last one queued; under udev->lock
 * @dropped: records lost per line because @fifo was full; under udev->lock
 */
struct uvdar_irq_reader {
	struct uvdar_irq_dev *udev;
	struct list_head node;
	DECLARE_KFIFO_PTR(fifo, struct uvdar_irq_event);
	bool overflow;
	u64 dropped[UVDAR_IRQ_MAX_LINES];
};

static void uvdar_irq_release_dev(struct kref *ref)
{
	struct uvdar_irq_dev *udev = container_of(ref, struct uvdar_irq_dev, ref);

	mutex_destroy(&udev->ctl_lock);
	kfree(udev);
}

/*
 * Queue one record for one reader. A full queue drops the new record rather
 * than the oldest: the reader then sees an unbroken past and the OVERFLOW flag
 * on the first record after the gap, exactly where the loss happened.
 */
static void uvdar_irq_push(struct uvdar_irq_reader *rd,
			   const struct uvdar_irq_event *ev)
{
	struct uvdar_irq_event rec = *ev;

	if (kfifo_is_full(&rd->fifo)) {
		rd->dropped[ev->line]++;
		rd->overflow = true;
		return;
	}
	if (rd->overflow)
		rec.flags |= UVDAR_IRQ_EVENT_OVERFLOW;
	rd->overflow = false;
	kfifo_put(&rd->fifo, rec);
}

static irqreturn_t uvdar_irq_handler(int irq, void *data)
{
	struct uvdar_irq_line *line = data;
	struct uvdar_irq_dev *udev = line->udev;
	struct uvdar_irq_event ev = {
		.line = line->index,
		.timestamp_ns = ktime_get_ns(),
	};
	struct uvdar_irq_reader *rd;

	spin_lock(&udev->lock);
	/*
	 * A level line stays asserted until user space has serviced the FPGA
	 * source, so mask it here; UVDAR_IRQ_IOC_ENABLE unmasks it.
	 */
	if (line->level) {
		disable_irq_nosync(irq);
		line->masked = true;
		line->masks++;
		ev.flags |= UVDAR_IRQ_EVENT_MASKED;
	}
	ev.seqno = ++line->seqno;
	list_for_each_entry(rd, &udev->readers, node)
		uvdar_irq_push(rd, &ev);
	spin_unlock(&udev->lock);

	wake_up_interruptible_poll(&udev->wait, EPOLLIN | EPOLLRDNORM);
	return IRQ_HANDLED;
}

static struct uvdar_irq_dev *uvdar_irq_from_file(struct file *file)
{
	struct uvdar_irq_reader *rd = file->private_data;

	return rd->udev;
}

static int uvdar_irq_open(struct inode *inode, struct file *file)
{
	/* misc_open() holds misc_mtx around this, so unbind cannot race it. */
	struct uvdar_irq_dev *udev = container_of(file->private_data,
						  struct uvdar_irq_dev, misc);
	struct uvdar_irq_reader *rd;
	int ret;

	rd = kzalloc(sizeof(*rd), GFP_KERNEL);
	if (!rd)
		return -ENOMEM;
	ret = kfifo_alloc(&rd->fifo, queue_len, GFP_KERNEL);
	if (ret) {
		kfree(rd);
		return ret;
	}
	rd->udev = udev;
	kref_get(&udev->ref);

	/* ctl_lock: a last release's re-arm of masked lines never overlaps a new opener. */
	mutex_lock(&udev->ctl_lock);
	spin_lock_irq(&udev->lock);
	list_add_tail(&rd->node, &udev->readers);
	spin_unlock_irq(&udev->lock);
	mutex_unlock(&udev->ctl_lock);

	file->private_data = rd;
	return nonseekable_open(inode, file);
}

/* Unmask a level line the handler masked; called with udev->ctl_lock held. */
static void uvdar_irq_unmask(struct uvdar_irq_line *line)
{
	struct uvdar_irq_dev *udev = line->udev;
	bool unmask;

	spin_lock_irq(&udev->lock);
	unmask = line->masked;
	line->masked = false;
	spin_unlock_irq(&udev->lock);
	if (unmask)
		enable_irq(line->irq);
}

/*
 * The last opener is gone, perhaps killed between a record and its re-arm:
 * re-arm every masked level line so that a restarted client is not left with a
 * line masked for good. A source that is still asserted fires once more with
 * nobody listening and is masked again, exactly as if it had fired while the
 * device was closed, so a new client still services its sources and re-arms
 * after opening. Lines disabled with UVDAR_IRQ_IOC_DISABLE stay disabled.
 */
static void uvdar_irq_rearm_all(struct uvdar_irq_dev *udev)
{
	bool idle;
	u32 i;

	mutex_lock(&udev->ctl_lock);
	spin_lock_irq(&udev->lock);
	idle = list_empty(&udev->readers) && !udev->gone;
	spin_unlock_irq(&udev->lock);
	if (idle)
		for (i = 0; i < udev->num_lines; i++)
			uvdar_irq_unmask(&udev->lines[i]);
	mutex_unlock(&udev->ctl_lock);
}

static int uvdar_irq_release(struct inode *inode, struct file *file)
{
	struct uvdar_irq_reader *rd = file->private_data;
	struct uvdar_irq_dev *udev = rd->udev;
	bool last;

	spin_lock_irq(&udev->lock);
	list_del(&rd->node);
	last = list_empty(&udev->readers);
	spin_unlock_irq(&udev->lock);
	if (last)
		uvdar_irq_rearm_all(udev);

	kfifo_free(&rd->fifo);
	kfree(rd);
	kref_put(&udev->ref, uvdar_irq_release_dev);
	return 0;
}

/* Wake-up condition of read(); called with udev->lock held. */
static bool uvdar_irq_readable(struct uvdar_irq_reader *rd)
{
	return !kfifo_is_empty(&rd->fifo) || rd->udev->gone;
}

static ssize_t uvdar_irq_read(struct file *file, char __user *buf,
			      size_t count, loff_t *ppos)
{
	struct uvdar_irq_reader *rd = file->private_data;
	struct uvdar_irq_dev *udev = rd->udev;
	struct uvdar_irq_event ev;
	size_t done = 0;
	int ret;

	if (count < sizeof(ev))
		return -EINVAL;

	do {
		spin_lock_irq(&udev->lock);
		if (kfifo_is_empty(&rd->fifo)) {
			if (done || udev->gone) {
				spin_unlock_irq(&udev->lock);
				return done ? done : -ENODEV;
			}
			if (file->f_flags & O_NONBLOCK) {
				spin_unlock_irq(&udev->lock);
				return -EAGAIN;
			}
			ret = wait_event_interruptible_lock_irq(udev->wait,
								uvdar_irq_readable(rd),
								udev->lock);
			if (ret || kfifo_is_empty(&rd->fifo)) {
				spin_unlock_irq(&udev->lock);
				return ret ? ret : -ENODEV;
			}
		}
		ret = kfifo_get(&rd->fifo, &ev);
		spin_unlock_irq(&udev->lock);

		/* The fifo is not empty and only this path removes records. */
		if (WARN_ON(!ret))
			return -EIO;
		if (copy_to_user(buf + done, &ev, sizeof(ev)))
			return -EFAULT;
		done += sizeof(ev);
	} while (count - done >= sizeof(ev));

	return done;
}

static __poll_t uvdar_irq_poll(struct file *file, poll_table *wait)
{
	struct uvdar_irq_reader *rd = file->private_data;
	struct uvdar_irq_dev *udev = rd->udev;
	__poll_t mask = 0;

	poll_wait(file, &udev->wait, wait);

	spin_lock_irq(&udev->lock);
	if (!kfifo_is_empty(&rd->fifo))
		mask |= EPOLLIN | EPOLLRDNORM;
	if (udev->gone)
		mask |= EPOLLHUP | EPOLLERR;
	spin_unlock_irq(&udev->lock);

	return mask;
}

/* Enable (re-arm) or disable one line; called with udev->ctl_lock held. */
static void uvdar_irq_set_enabled(struct uvdar_irq_line *line, bool enable)
{
	if (!enable) {
		if (line->enabled) {
			line->enabled = false;
			disable_irq(line->irq);
		}
		return;
	}

	/* The disable depth is (!enabled + masked); undo each part once. */
	uvdar_irq_unmask(line);
	if (!line->enabled) {
		line->enabled = true;
		enable_irq(line->irq);
	}
}

static long uvdar_irq_ioctl_line(struct uvdar_irq_dev *udev, unsigned int cmd,
				 u32 __user *argp)
{
	u32 index;
	long ret = 0;

	if (get_user(index, argp))
		return -EFAULT;

	mutex_lock(&udev->ctl_lock);
	if (udev->gone)
		ret = -ENODEV;
	else if (index >= udev->num_lines)
		ret = -EINVAL;
	else
		uvdar_irq_set_enabled(&udev->lines[array_index_nospec(index, udev->num_lines)],
				      cmd == UVDAR_IRQ_IOC_ENABLE);
	mutex_unlock(&udev->ctl_lock);
	return ret;
}

static long uvdar_irq_line_info(struct uvdar_irq_dev *udev, void __user *argp)
{
	struct uvdar_irq_line_info info;
	struct uvdar_irq_line *line;

	if (copy_from_user(&info, argp, sizeof(info)))
		return -EFAULT;
	if (info.line >= udev->num_lines)
		return -EINVAL;
	/* User-chosen index: no speculative out-of-bounds load past the check. */
	line = &udev->lines[array_index_nospec(info.line, udev->num_lines)];

	memset(&info, 0, sizeof(info));
	info.line = line->index;
	info.trigger = line->level ? UVDAR_IRQ_TRIGGER_LEVEL :
				     UVDAR_IRQ_TRIGGER_EDGE;
	mutex_lock(&udev->ctl_lock);
	info.enabled = line->enabled;
	mutex_unlock(&udev->ctl_lock);
	spin_lock_irq(&udev->lock);
	info.masked = line->masked;
	spin_unlock_irq(&udev->lock);
	strscpy(info.name, line->name, sizeof(info.name));

	return copy_to_user(argp, &info, sizeof(info)) ? -EFAULT : 0;
}

static long uvdar_irq_counters(struct uvdar_irq_reader *rd, void __user *argp)
{
	struct uvdar_irq_dev *udev = rd->udev;
	struct uvdar_irq_counters cnt;
	struct uvdar_irq_line *line;

	if (copy_from_user(&cnt, argp, sizeof(cnt)))
		return -EFAULT;
	if (cnt.line >= udev->num_lines)
		return -EINVAL;
	line = &udev->lines[array_index_nospec(cnt.line, udev->num_lines)];

	memset(&cnt, 0, sizeof(cnt));
	cnt.line = line->index;
	spin_lock_irq(&udev->lock);
	cnt.interrupts = line->seqno;
	cnt.masks = line->masks;
	cnt.dropped = rd->dropped[line->index];
	spin_unlock_irq(&udev->lock);

	return copy_to_user(argp, &cnt, sizeof(cnt)) ? -EFAULT : 0;
}

static long uvdar_irq_window_info(struct uvdar_irq_dev *udev, void __user *argp)
{
	struct uvdar_irq_window_info info;
	struct uvdar_irq_window *win;

	if (copy_from_user(&info, argp, sizeof(info)))
		return -EFAULT;
	if (info.index >= udev->num_windows)
		return -EINVAL;
	win = &udev->windows[array_index_nospec(info.index, udev->num_windows)];

	memset(&info, 0, sizeof(info));
	info.index = win - udev->windows;
	info.phys = win->phys;
	info.size = win->size;
	info.mmap_offset = win->offset;
	strscpy(info.name, win->name, sizeof(info.name));

	return copy_to_user(argp, &info, sizeof(info)) ? -EFAULT : 0;
}

static long uvdar_irq_ioctl(struct file *file, unsigned int cmd,
			    unsigned long arg)
{
	struct uvdar_irq_reader *rd = file->private_data;
	struct uvdar_irq_dev *udev = rd->udev;
	void __user *argp = (void __user *)arg;
	struct uvdar_irq_device_info dinfo = {
		.num_lines = udev->num_lines,
		.num_windows = udev->num_windows,
		.queue_len = kfifo_size(&rd->fifo),
	};

	switch (cmd) {
	case UVDAR_IRQ_IOC_DEVICE_INFO:
		return copy_to_user(argp, &dinfo, sizeof(dinfo)) ? -EFAULT : 0;
	case UVDAR_IRQ_IOC_LINE_INFO:
		return uvdar_irq_line_info(udev, argp);
	case UVDAR_IRQ_IOC_ENABLE:
	case UVDAR_IRQ_IOC_DISABLE:
		return uvdar_irq_ioctl_line(udev, cmd, argp);
	case UVDAR_IRQ_IOC_COUNTERS:
		return uvdar_irq_counters(rd, argp);
	case UVDAR_IRQ_IOC_WINDOW_INFO:
		return uvdar_irq_window_info(udev, argp);
	default:
		return -ENOTTY;
	}
}

static int uvdar_irq_mmap(struct file *file, struct vm_area_struct *vma)
{
	struct uvdar_irq_dev *udev = uvdar_irq_from_file(file);
	u64 off = (u64)vma->vm_pgoff << PAGE_SHIFT;
	u64 len = vma->vm_end - vma->vm_start;
	struct uvdar_irq_window *win;
	bool gone;
	u32 i;

	spin_lock_irq(&udev->lock);
	gone = udev->gone;
	spin_unlock_irq(&udev->lock);
	if (gone)
		return -ENODEV;
	/* A private (copy-on-write) mapping of device registers makes no sense. */
	if (!(vma->vm_flags & VM_SHARED))
		return -EINVAL;
	for (i = 0; i < udev->num_windows; i++) {
		win = &udev->windows[i];
		if (off >= win->offset && len <= win->size &&
		    off - win->offset <= win->size - len)
			break;
	}
	if (i == udev->num_windows)
		return -EINVAL;

	/*
	 * Registers: uncached. io_remap_pfn_range() marks the area VM_IO |
	 * VM_PFNMAP | VM_DONTEXPAND | VM_DONTDUMP itself on every kernel this
	 * builds for (6.1 to 6.12), so no flag is set here (vm_flags became
	 * read-only in 6.3).
	 */
	vma->vm_page_prot = pgprot_noncached(vma->vm_page_prot);
	return io_remap_pfn_range(vma, vma->vm_start,
				  (win->phys + (off - win->offset)) >> PAGE_SHIFT,
				  len, vma->vm_page_prot);
}

static const struct file_operations uvdar_irq_fops = {
	.owner = THIS_MODULE,
	.open = uvdar_irq_open,
	.release = uvdar_irq_release,
	.read = uvdar_irq_read,
	.poll = uvdar_irq_poll,
	.unlocked_ioctl = uvdar_irq_ioctl,
	.compat_ioctl = compat_ptr_ioctl,
	.mmap = uvdar_irq_mmap,
	/* No .llseek (no_llseek is gone in 6.12): nonseekable_open() gives ESPIPE. */
};

/* Last devm action: drops the bound device's reference once the IRQs are freed. */
static void uvdar_irq_put_action(void *data)
{
	struct uvdar_irq_dev *udev = data;

	kref_put(&udev->ref, uvdar_irq_release_dev);
}

/*
 * Runs after misc_deregister() and before the IRQs are freed: from here on no
 * ioctl touches an IRQ and the handlers queue nothing; open files are woken to
 * see EPOLLHUP.
 */
static void uvdar_irq_gone_action(void *data)
{
	struct uvdar_irq_dev *udev = data;

	mutex_lock(&udev->ctl_lock);
	spin_lock_irq(&udev->lock);
	udev->gone = true;
	spin_unlock_irq(&udev->lock);
	mutex_unlock(&udev->ctl_lock);
	wake_up_interruptible_poll(&udev->wait, EPOLLHUP | EPOLLERR);
}

static void uvdar_irq_deregister_action(void *data)
{
	struct uvdar_irq_dev *udev = data;

	misc_deregister(&udev->misc);
}

/* Runs after the line's IRQ is freed: leave the descriptor as we found it. */
static void uvdar_irq_unlazy_action(void *data)
{
	struct uvdar_irq_line *line = data;

	if (line->level)
		irq_clear_status_flags(line->irq, IRQ_DISABLE_UNLAZY);
}

static int uvdar_irq_probe_windows(struct platform_device *pdev,
				   struct uvdar_irq_dev *udev)
{
	struct device *dev = &pdev->dev;
	struct uvdar_irq_window *win;
	struct resource *res;
	const char *name;
	u32 i;

	for (i = 0; (res = platform_get_resource(pdev, IORESOURCE_MEM, i)); i++) {
		if (i == UVDAR_IRQ_MAX_WINDOWS)
			return dev_err_probe(dev, -EINVAL, "more than %d reg windows\n",
					     UVDAR_IRQ_MAX_WINDOWS);
		if (!PAGE_ALIGNED(res->start) || !PAGE_ALIGNED(resource_size(res)))
			return dev_err_probe(dev, -EINVAL,
					     "reg window %pR is not page aligned\n", res);
		win = &udev->windows[i];
		/* Without reg-names the resource carries the node name. */
		strscpy(win->name, res->name ?: "", sizeof(win->name));
		/*
		 * Claim the window (IORESOURCE_BUSY): another driver's claim then fails,
		 * and with CONFIG_IO_STRICT_DEVMEM /dev/mem refuses to map it.
		 */
		name = devm_kasprintf(dev, GFP_KERNEL, "uvdar_irq %s", win->name);
		if (!name)
			return -ENOMEM;
		if (!devm_request_mem_region(dev, res->start, resource_size(res), name))
			return dev_err_probe(dev, -EBUSY, "reg window %pR is claimed already\n",
					     res);
		win->phys = res->start;
		win->size = resource_size(res);
		/* Indexed by physical address like /dev/mem: one mapping code for both. */
		win->offset = win->phys;
	}
	udev->num_windows = i;
	return 0;
}

static int uvdar_irq_probe_line(struct platform_device *pdev,
				struct uvdar_irq_dev *udev, u32 index)
{
	struct device *dev = &pdev->dev;
	struct uvdar_irq_line *line = &udev->lines[index];
	const char *name, *irq_name;
	u32 i;
	int ret;

	ret = of_property_read_string_index(dev->of_node, "interrupt-names",
					    index, &name);
	if (ret)
		return dev_err_probe(dev, ret, "interrupt %u has no name\n", index);
	if (strscpy(line->name, name, sizeof(line->name)) < 0)
		return dev_err_probe(dev, -EINVAL, "interrupt name %s too long\n", name);
	/* User space finds lines by name, so a name must not repeat. */
	for (i = 0; i < index; i++)
		if (!strcmp(udev->lines[i].name, line->name))
			return dev_err_probe(dev, -EINVAL, "interrupt name %s repeated\n", name);

	ret = platform_get_irq(pdev, index);
	if (ret < 0)
		return ret;
	line->irq = ret;
	line->udev = udev;
	line->index = index;
	line->enabled = true;
	line->level = irq_get_trigger_type(line->irq) & IRQ_TYPE_LEVEL_MASK;
	irq_name = devm_kasprintf(dev, GFP_KERNEL, "uvdar-%s", line->name);
	if (!irq_name)
		return -ENOMEM;

	/*
	 * Mask a level line in the controller at once rather than lazily on its
	 * next assertion: that next assertion would be acknowledged and lost,
	 * while a masked one stays pending and fires when user space re-arms.
	 */
	if (line->level)
		irq_set_status_flags(line->irq, IRQ_DISABLE_UNLAZY);
	ret = devm_add_action_or_reset(dev, uvdar_irq_unlazy_action, line);
	if (ret)
		return ret;

	ret = devm_request_irq(dev, line->irq, uvdar_irq_handler, 0, irq_name, line);
	if (ret)
		return dev_err_probe(dev, ret, "cannot request irq %d (%s)\n",
				     line->irq, line->name);
	return 0;
}

static int uvdar_irq_probe(struct platform_device *pdev)
{
	struct device *dev = &pdev->dev;
	struct uvdar_irq_dev *udev;
	int count, ret;
	u32 i;

	count = platform_irq_count(pdev);
	if (count < 0)
		return dev_err_probe(dev, count, "cannot count interrupts\n");
	if (count == 0 || count > UVDAR_IRQ_MAX_LINES)
		return dev_err_probe(dev, -EINVAL, "needs 1 to %d interrupts, has %d\n",
				     UVDAR_IRQ_MAX_LINES, count);
	ret = of_property_count_strings(dev->of_node, "interrupt-names");
	if (ret != count)
		return dev_err_probe(dev, -EINVAL, "%d interrupts but %d interrupt-names\n",
				     count, ret);

	udev = kzalloc(struct_size(udev, lines, count), GFP_KERNEL);
	if (!udev)
		return -ENOMEM;
	kref_init(&udev->ref);
	spin_lock_init(&udev->lock);
	mutex_init(&udev->ctl_lock);
	init_waitqueue_head(&udev->wait);
	INIT_LIST_HEAD(&udev->readers);
	udev->num_lines = count;
	ret = devm_add_action_or_reset(dev, uvdar_irq_put_action, udev);
	if (ret)
		return ret;

	ret = uvdar_irq_probe_windows(pdev, udev);
	if (ret)
		return ret;
	for (i = 0; i < udev->num_lines; i++) {
		ret = uvdar_irq_probe_line(pdev, udev, i);
		if (ret)
			return ret;
	}
	ret = devm_add_action_or_reset(dev, uvdar_irq_gone_action, udev);
	if (ret)
		return ret;

	udev->misc.minor = MISC_DYNAMIC_MINOR;
	udev->misc.fops = &uvdar_irq_fops;
	udev->misc.parent = dev;
	/*
	 * The device is named after the node without its unit address: the node
	 * uvdar-irq@ff200000 gives /dev/uvdar-irq, the name the daemon opens; any
	 * other node gets its own name. Node names must therefore be unique among
	 * uvdar,uvdar-irq nodes (a repeated one fails misc_register()).
	 */
	udev->misc.name = devm_kasprintf(dev, GFP_KERNEL, "%pOFn", dev->of_node);
	if (!udev->misc.name)
		return -ENOMEM;
	ret = misc_register(&udev->misc);
	if (ret)
		return dev_err_probe(dev, ret, "cannot register misc device\n");
	ret = devm_add_action_or_reset(dev, uvdar_irq_deregister_action, udev);
	if (ret)
		return ret;

	dev_info(dev, "%u lines, %u windows, /dev/%s\n", udev->num_lines,
		 udev->num_windows, udev->misc.name);
	return 0;
}

static const struct of_device_id uvdar_irq_of_match[] = {
	{ .compatible = "uvdar,uvdar-irq" },
	{ }
};
MODULE_DEVICE_TABLE(of, uvdar_irq_of_match);

static struct platform_driver uvdar_irq_driver = {
	.probe = uvdar_irq_probe,
	.driver = {
		.name = "uvdar-irq",
		.of_match_table = uvdar_irq_of_match,
	},
};
module_platform_driver(uvdar_irq_driver);

MODULE_DESCRIPTION("UVDAR FPGA interrupts and register windows for user space");
MODULE_AUTHOR("uvdar-hps project");
MODULE_LICENSE("GPL");
