"""ROS_DOMAIN_IDs held by lock files, shared by the tests, the benchmarks and the tools on one machine, so that
no two runs' nodes meet (one run's messages would be recorded, and counted, by the other)."""
import fcntl
import random

LOCK_PATTERN = "/tmp/mtaps-test-domain-{}.lock"
TEST_DOMAINS = range(1, 101)


def hold(domain: int, wait: bool = True):
    """The open lock file of `domain` (closing it frees the domain), or None if busy and not `wait`."""
    lock = open(LOCK_PATTERN.format(domain), "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
    return lock


def hold_any(domains=TEST_DOMAINS):
    """(domain, lock) for a free one of `domains`, tried in random order (parallel runs rarely collide), or
    None when all are busy."""
    candidates = list(domains)
    random.shuffle(candidates)
    for domain in candidates:
        lock = hold(domain, wait=False)
        if lock is not None:
            return domain, lock
    return None
