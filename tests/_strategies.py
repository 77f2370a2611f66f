"""What the property-based tests share: hypothesis settings (bounded, derandomised, no deadline)
and a text strategy without surrogate characters."""
from hypothesis import HealthCheck
from hypothesis import strategies as st

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


def TEXT(max_size):
    return st.text(st.characters(blacklist_categories=("Cs",)), max_size=max_size)
