"""Whether a topic has subscribers, asked of DDS now and then, for publishers that skip a
message nobody would receive (a volatile topic: nobody can tell the difference)."""

from __future__ import annotations

from rclpy.publisher import Publisher

# calls between two questions: at 100 Hz a new subscriber gets its first message within 0.1 s
LISTENED_EVERY = 10


class Listened:
    """Whether ``publisher`` has subscribers, asked of DDS once every ``every`` calls (each
    question costs as much as the rest of an idle arm's tick)."""

    def __init__(self, publisher: Publisher, every: int = LISTENED_EVERY) -> None:
        self.publisher, self.every = publisher, every
        self.calls, self.answer = 0, False

    def __call__(self) -> bool:
        if self.calls % self.every == 0:
            self.answer = self.publisher.get_subscription_count() > 0
        self.calls += 1
        return self.answer
