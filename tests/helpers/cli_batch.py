"""Run many ``paintnet`` command lines in one fresh process, each as the console script would.

``python -m tests.helpers.cli_batch JOBS.json RESULTS.json``: ``JOBS.json`` is a list of argv
lists; each is passed to :func:`paintnet.cli.main` with the process's own stdout and stderr
(file descriptors 1 and 2, so what native code prints is caught too) sent to files of its own,
and an exception escaping ``main`` is printed as the interpreter would (a ``Traceback``, exit
status 1). ``RESULTS.json`` gets ``{"rc", "stdout", "stderr"}`` per job. This spares the
corpus test a 2-second interpreter start per file (``tests/io/test_mesh_corpus.py``).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import traceback


def _one(argv: list[str]) -> dict:
    from paintnet.cli import main

    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        try:
            rc = main(argv)
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else 1
        except BaseException:
            traceback.print_exc()
            rc = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
        out.seek(0)
        err.seek(0)
        return {"rc": rc, "stdout": out.read().decode(), "stderr": err.read().decode()}


def run(jobs_path: str, results_path: str) -> None:
    with open(jobs_path, encoding="utf-8") as f:
        jobs = json.load(f)
    results = [_one(argv) for argv in jobs]
    with open(results_path, "w", encoding="utf-8") as f:
        json.dump(results, f)


if __name__ == "__main__":
    run(sys.argv[1], sys.argv[2])
