"""Run a command of scripts/ inside the test's process, with what its subprocess would give.

``run_script('analyze.py', *args)`` calls ``scripts/analyze.py``'s ``main(list(args))`` and
returns a :class:`subprocess.CompletedProcess` whose ``returncode``, ``stdout`` and ``stderr``
are those of ``python scripts/analyze.py *args``:

- stdout and stderr are captured separately (``sys.stdout``/``sys.stderr`` are redirected for
  the call, so each keeps its own stream);
- a ``SystemExit`` ends the call as the interpreter ends a process: no code is status 0, an
  int is that status, anything else (the scripts' one-line ``SystemExit(msg)`` errors) is
  printed on stderr with status 1;
- warnings are shown on the captured stderr under the interpreter's default filters, as the
  subprocess would print them;
- any other exception propagates, so a crash is a test error with its traceback.

Each script is imported once per test process by its bare name, with scripts/ on the path
during the import only, as ``scripts/flexlink`` runs them (they import each other by bare
name): numpy, scipy and the flexlink cores are paid once, not once per call. The scripts keep
no state between calls (their ``main`` builds its parser, returns the status and writes
figures with the Agg backend it selects), and read no environment variable.
"""

import contextlib
import importlib
import io
import subprocess
import sys
import warnings
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'scripts'
#: The interpreter's default warning filters (the ``warnings`` module documentation): what a
#: plain ``python script.py`` hides.
HIDDEN_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                     ResourceWarning)


def import_script(name: str) -> ModuleType:
    """Import scripts/<name>.py by its bare name, with scripts/ on sys.path meanwhile."""
    sys.path.insert(0, str(SCRIPTS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(SCRIPTS))


def exit_status(code: object, stderr: io.StringIO) -> int:
    """Return the process status of ``SystemExit(code)``, printing a message code on stderr."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=stderr)
    return 1


def run_script(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    """Run ``scripts/<script>``'s ``main(list(args))`` here; return its status and output."""
    main = import_script(Path(script).stem).main
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr), \
            warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter('default')
        for category in HIDDEN_BY_DEFAULT:
            warnings.simplefilter('ignore', category)
        try:
            status = exit_status(main(list(args)), stderr)
        except SystemExit as done:
            status = exit_status(done.code, stderr)
        finally:
            for w in shown:
                stderr.write(warnings.formatwarning(w.message, w.category, w.filename,
                                                    w.lineno, w.line))
    return subprocess.CompletedProcess([str(SCRIPTS / script), *args], status,
                                       stdout.getvalue(), stderr.getvalue())


def assert_refused_in_one_line(done: subprocess.CompletedProcess[str], named: str) -> None:
    """Assert argparse's kind of refusal: status 2, one stderr line naming ``named``, no stdout."""
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], done.stderr
    assert done.stdout == ''
