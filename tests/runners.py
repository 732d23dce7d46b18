"""Runners for the grid stages (`run(task, args)`): a process pool's, for the tests that check
a map is the same with any executor and chunking."""


def pool_runner(pool):
    """run(task, args) on a concurrent.futures pool, results in order."""

    def run(task, args):
        return [f.result() for f in [pool.submit(task, *a) for a in args]]

    return run
