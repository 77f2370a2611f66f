"""Stand-in models for the closed-loop tests: a ``tasks.feeds.Feed`` made of one function of the
posture (the match set it returns), the batch made of one call per posture."""

from tasks.feeds import _stacked


class FakeFeed:
    """A feed whose maps at a posture are ``self.maps(posture_deg)``; subclasses say what they are."""

    def maps(self, posture_deg):  # pragma: no cover - each stand-in has its own
        raise ValueError("a FakeFeed subclass says what its maps are")

    def at(self, posture_deg, hand=None, goal=None):
        return self.maps(posture_deg)

    def batch(self, postures_deg, hands=None, goals=None):
        return _stacked([self.maps(p) for p in postures_deg])
