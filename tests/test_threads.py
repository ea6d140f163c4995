"""The threads helpers: results in order, and BLAS limited to one thread however many calls overlap."""

import threading

from threadpoolctl import threadpool_info

from ishm._threads import one_blas_thread, thread_map


def _blas_threads() -> list:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_thread_map_keeps_the_order():
    assert thread_map(lambda x: x * x, range(10)) == [x * x for x in range(10)]


def test_overlapping_calls_restore_blas_as_they_found_it():
    before = _blas_threads()
    inside, first_in, second_out = [], threading.Event(), threading.Event()

    def first():
        with one_blas_thread():
            inside.append(_blas_threads())
            first_in.set()
            second_out.wait(10)              # the second call leaves while the first is still in
            inside.append(_blas_threads())

    t = threading.Thread(target=first)
    t.start()
    first_in.wait(10)
    with one_blas_thread():
        inside.append(_blas_threads())
    second_out.set()
    t.join(10)
    assert all(n == 1 for counts in inside for n in counts)
    assert _blas_threads() == before
