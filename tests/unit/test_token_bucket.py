"""sitl_common.token_bucket: the wall-time allowance the links give to untrusted senders."""

from __future__ import annotations

from sitl_common.token_bucket import TokenBucket


def test_token_bucket_rate_and_burst():
    b = TokenBucket(10.0, 3.0)
    assert [b.allows(0.0) and (b.spend() or True) for _ in range(5)] == [True, True, True, False, False]
    assert not b.allows(0.05)  # half a token
    assert b.allows(0.1)
    b.spend(5.0)  # a large piece of work is paid for by a longer wait
    assert not b.allows(0.45) and b.allows(0.65)
    b.spend()
    assert not b.allows(0.0)  # an earlier clock reading refills nothing
