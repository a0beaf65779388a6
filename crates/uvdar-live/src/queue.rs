// SPDX-License-Identifier: MIT OR Apache-2.0
//! One client's bounded send queue: a byte budget, images dropped first, status never.

use std::collections::VecDeque;

use tungstenite::Message;

/// What a queued message is, for the drop order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Class {
    /// `/camera/image`: dropped first.
    Image,
    /// Every other channel and error replies: dropped when no image is left to drop.
    Data,
    /// `/uvdar/status`, `serverInfo`, `advertise`: never dropped (small, about one a second).
    Keep,
}

#[derive(Debug)]
struct Item {
    class: Class,
    len: usize,
    msg: Message,
}

/// The queue.
#[derive(Debug)]
pub(crate) struct SendQueue {
    items: VecDeque<Item>,
    bytes: usize,
    budget: usize,
    /// Messages dropped (all classes).
    pub dropped: u64,
    /// Of those, images.
    pub dropped_images: u64,
}

impl SendQueue {
    pub(crate) fn new(budget: usize) -> Self {
        Self {
            items: VecDeque::new(),
            bytes: 0,
            budget,
            dropped: 0,
            dropped_images: 0,
        }
    }

    /// Bytes waiting.
    pub(crate) fn bytes(&self) -> usize {
        self.bytes
    }

    /// Whether nothing waits.
    pub(crate) fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    fn count_drop(&mut self, class: Class) {
        self.dropped += 1;
        if class == Class::Image {
            self.dropped_images += 1;
        }
    }

    fn remove_oldest(&mut self, class: Class) -> bool {
        match self.items.iter().position(|i| i.class == class) {
            Some(at) => {
                if let Some(item) = self.items.remove(at) {
                    self.bytes -= item.len;
                    self.count_drop(class);
                }
                true
            }
            None => false,
        }
    }

    /// Queues `msg` of `len` bytes, dropping older messages (images first) or `msg` itself to
    /// stay within the budget; a [`Class::Keep`] message is always queued.
    pub(crate) fn push(&mut self, class: Class, len: usize, msg: Message) {
        if class != Class::Keep {
            if len > self.budget {
                self.count_drop(class);
                return;
            }
            while self.bytes + len > self.budget {
                if self.remove_oldest(Class::Image) {
                    continue;
                }
                if class == Class::Image || !self.remove_oldest(Class::Data) {
                    self.count_drop(class);
                    return;
                }
            }
        }
        self.bytes += len;
        self.items.push_back(Item { class, len, msg });
    }

    /// The oldest message.
    pub(crate) fn pop(&mut self) -> Option<Message> {
        let item = self.items.pop_front()?;
        self.bytes -= item.len;
        Some(item.msg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(tag: u8, len: usize) -> Message {
        let mut v = vec![0; len];
        v[0] = tag;
        Message::Binary(v.into())
    }

    fn tags(q: &mut SendQueue) -> Vec<u8> {
        std::iter::from_fn(|| q.pop())
            .map(|m| m.into_data()[0])
            .collect()
    }

    #[test]
    fn images_go_first_then_data_and_status_never() {
        let mut q = SendQueue::new(100);
        q.push(Class::Image, 40, msg(1, 40));
        q.push(Class::Data, 30, msg(2, 30));
        q.push(Class::Keep, 10, msg(3, 10));
        // 80 queued; 30 more data: the image goes.
        q.push(Class::Data, 30, msg(4, 30));
        assert_eq!((q.dropped, q.dropped_images, q.bytes()), (1, 1, 70));
        // A new image that does not fit with the data: the new image is dropped, not the data.
        q.push(Class::Image, 40, msg(5, 40));
        assert_eq!((q.dropped, q.dropped_images), (2, 2));
        // More data: the oldest data goes.
        q.push(Class::Data, 50, msg(6, 50));
        // Status beyond the budget is still kept.
        q.push(Class::Keep, 500, msg(7, 1));
        assert_eq!(tags(&mut q), [3, 4, 6, 7]);
        assert_eq!((q.dropped, q.dropped_images), (3, 2));
        assert!(q.is_empty());
        assert_eq!(q.bytes(), 0);
    }

    #[test]
    fn oversized_message_is_dropped_alone() {
        let mut q = SendQueue::new(10);
        q.push(Class::Data, 5, msg(1, 5));
        q.push(Class::Data, 11, msg(2, 11));
        assert_eq!(q.dropped, 1);
        assert_eq!(tags(&mut q), [1]);
    }
}
