"""Sphinx extension: pages that print what the code computes, at build time.

Directives (MyST syntax, a fenced block with the directive name):

``{mct-generated} NAME``
    Markdown returned by ``mct_model_text.section(NAME)`` (equations from the SymPy model, the
    eigenvalue table, the CLI reference, ``settings:pkg.mod.Class`` for the fields of a
    settings dataclass), parsed in place.
``{mct-run-example} examples/ex_NAME.py``
    Runs the example script (a fresh interpreter, the repository root as working directory,
    ``MPLBACKEND=Agg``) and shows its source and what it printed. A failing example or one
    that exceeds the time limit (``EXAMPLE_TIMEOUT_S``) fails the build: an example that no
    longer runs must not be shown as if it did. The runs start in the background when reading
    starts (``env-before-read-docs``).

Docstrings (``autodoc-process-docstring``, after numpydoc has turned them into reST):

* ``|x|`` written for an absolute value is plain text, not a reST substitution: pipes outside
  inline literals, roles and table lines are escaped;
* a docstring that is still not valid reST (e.g. an indented continuation docutils cannot
  place) is shown verbatim as a literal block instead of failing the build, and the build log
  names it (``mct-docs: docstring of ... shown verbatim``) so its owner can fix it.

Equation numbers (``math_number_all = True`` in ``conf.py``): Sphinx numbers every ``{math}``
directive then, but MyST's ``$$ ... $$`` blocks only when they carry a label. The transform
:class:`NumberAllEquations` gives the unlabelled ones a label too and numbers all display
equations of a page in the order they appear. A ``$$ ... $$ (label)`` keeps its label, so
``{eq}`label``` cites it with its number.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import docutils.core
import docutils.utils
from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.transforms import SphinxTransform
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

import mct_model_text

LOG = logging.getLogger(__name__)
REPO = Path(__file__).resolve().parents[2]
# Each example is meant to take well under a minute; the hard limit leaves room for a loaded
# CI machine, so that a slow neighbour does not fail the build.
EXAMPLE_TIMEOUT_S = 120.0
#: Examples started when reading starts, one at a time beside Sphinx itself (2 cores): key
#: ``(script, args)`` -> future of ``run_example``. A directive waits for its own result.
_STARTED: dict[tuple[str, str], Future] = {}
_STARTED_PID: list[int] = []   # the process that owns the futures (a forked reader does not)
_DIRECTIVE = re.compile(r"^```\{mct-run-example\}\s+(\S+)\s*\n((?::\w+:.*\n)*)", re.M)


def _parse_markdown(directive: SphinxDirective, text: str) -> list[nodes.Node]:
    container = nodes.container()
    directive.state.nested_parse(StringList(text.splitlines(), source="mct-generated"),
                                 directive.content_offset, container)
    return container.children


class GeneratedDirective(SphinxDirective):
    """Insert the Markdown of one ``mct_model_text`` section."""

    required_arguments = 1
    has_content = False

    def run(self):
        name = self.arguments[0]
        t0 = time.perf_counter()
        try:
            text = mct_model_text.section(name)
        except ValueError as exc:
            raise self.error(str(exc)) from exc
        LOG.info(f"mct-generated {name}: {time.perf_counter() - t0:.2f} s")
        return _parse_markdown(self, text)


def run_example(path: Path, args: list[str] | None = None,
                timeout: float = EXAMPLE_TIMEOUT_S) -> tuple[str, float]:
    """Run one example script; return its stdout and the wall time (s).

    Parameters
    ----------
    path : Path
        The script.
    args : list of str, optional
        Command-line arguments of the script.
    timeout : float
        Budget, s.

    Raises
    ------
    RuntimeError
        If the script exits non-zero or takes longer than ``timeout`` seconds.
    """
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, str(path), *(args or [])], cwd=REPO, env=env,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise RuntimeError(f"example {path.name} took longer than {timeout:.0f} s") from exc
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"example {path.name} failed (exit {proc.returncode}):\n"
                           f"{proc.stderr[-3000:]}")
    return proc.stdout, wall


class RunExampleDirective(SphinxDirective):
    """Show an example's source and the output of running it now.

    Options
    -------
    args
        Command-line arguments; ``{outdir}`` stands for ``_examples/`` inside the HTML output,
        where an example may write files that the page then links to.
    embed
        A file the example wrote into ``{outdir}``: the page shows it in an iframe (HTML) and
        links to it.
    """

    required_arguments = 1
    has_content = False
    option_spec = {"args": directives.unchanged, "embed": directives.unchanged}

    def run(self):
        rel = self.arguments[0]
        path = REPO / rel
        if not path.is_file():
            raise self.error(f"example {rel} does not exist")
        self.env.note_dependency(str(path))
        outdir = Path(self.env.app.outdir) / "_examples"
        outdir.mkdir(parents=True, exist_ok=True)
        args = _expand_args(self.options.get("args", ""), outdir)
        # In a forked parallel reader the background threads do not exist: run it here.
        own = _STARTED_PID == [os.getpid()]
        started = _STARTED.pop((rel, self.options.get("args", "").strip()), None) if own else None
        try:
            out, wall = started.result() if started else run_example(path, args)
        except RuntimeError as exc:
            raise self.error(str(exc)) from exc
        LOG.info(f"mct-run-example {rel}: {wall:.1f} s")
        fence = "````"
        shown = " ".join(["python", rel, *(shlex.quote(a.replace(str(outdir) + os.sep, ""))
                                            for a in args)])
        # What it printed first (that is what the reader came for), then the source.
        text = [
            f"`{shown}` printed (this run took {wall:.1f} s while the documentation was "
            "built):", "",
            f"{fence}text", out.rstrip() or "(no output)", fence, "",
            f"{fence}{{literalinclude}} /../{rel}", ":language: python", f":caption: {rel}",
            f"{fence}",
        ]
        embed = self.options.get("embed")
        if embed:
            target = outdir / embed
            if not target.is_file():
                raise self.error(f"example {rel} did not write {embed} into {outdir}")
            # Pages may sit in sub-folders; the output tree mirrors the source tree.
            depth = self.env.docname.count("/")
            href = "../" * depth + f"_examples/{embed}"
            text += ["", f"{fence}{{raw}} html",
                     f'<p><a href="{href}">Open {embed} in its own tab</a></p>',
                     f'<iframe src="{href}" style="width:100%;height:480px;border:0" '
                     f'title="{embed}"></iframe>', fence]
        return _parse_markdown(self, "\n".join(text))


# Inline literals and roles (``...``, `...`, :role:`...`): pipes inside them are content.
_CODE_SPAN = re.compile(r"(``.+?``|(?::[\w:+-]+:)?`[^`]+`_?_?)")
# docutils messages that only mean "this is a Sphinx role/directive", not broken markup.
_SPHINX_ONLY = ("Unknown interpreted text role", "Unknown directive type",
                'No role entry for', 'No directive entry for', 'Trying "')


def escape_pipes(line: str) -> str:
    """Escape ``|`` outside code spans, except on table and line-block lines."""
    stripped = line.lstrip()
    if stripped.startswith(("|", "+")) or "|" not in line:
        return line
    parts = _CODE_SPAN.split(line)
    return "".join(p if k % 2 else p.replace("|", r"\|") for k, p in enumerate(parts))


def rest_problems(text: str, env=None) -> list[str]:
    """Messages of docutils (warning level and up) about ``text``, Sphinx-only ones left out.

    ``env`` (the Sphinx build environment) lets Sphinx's own roles run during the check.
    """
    settings = {"report_level": 5, "halt_level": 5, "warning_stream": False,
                "file_insertion_enabled": False, "raw_enabled": False, "env": env}
    doctree = docutils.core.publish_doctree(text, settings_overrides=settings)
    out = []
    for msg in doctree.findall(nodes.system_message):
        body = msg.astext()
        if msg["level"] >= 2 and not any(k in body for k in _SPHINX_ONLY):
            out.append(body.splitlines()[0] if body else "?")
    return out


def process_docstring(app, what, name, obj, options, lines) -> None:
    """Escape absolute-value pipes; show invalid reST verbatim (see the module docstring)."""
    lines[:] = [escape_pipes(ln) for ln in lines]
    if not lines:
        return
    problems = rest_problems("\n".join(lines), app.env)
    if problems:
        LOG.info(f"mct-docs: docstring of {name} shown verbatim (not valid reST: "
                 f"{problems[0]})")
        lines[:] = ["::", "", *("    " + ln for ln in lines), ""]


def _expand_args(args: str, outdir: Path) -> list[str]:
    """Split an ``:args:`` option and put the example output folder in for ``{outdir}``."""
    return [a.replace("{outdir}", str(outdir)) for a in shlex.split(args)]


def start_examples(app, env, docnames) -> None:
    """Start the ``mct-run-example`` runs of the pages about to be read, in the background.

    The examples are independent scripts, so running them (one at a time) while Sphinx reads
    the other pages saves most of their wall time. Only pages that this build reads are
    scanned, so an incremental build runs nothing it does not show. The directives collect
    the results and still fail the build when an example fails.
    """
    outdir = Path(app.outdir) / "_examples"
    outdir.mkdir(parents=True, exist_ok=True)
    _STARTED_PID[:] = [os.getpid()]
    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mct-example")
    with_examples = []
    for docname in list(docnames):
        md = Path(env.doc2path(docname))
        if md.suffix != ".md" or not md.is_file():
            continue
        found = False
        for m in _DIRECTIVE.finditer(md.read_text()):
            found = True
            rel = m.group(1)
            opts = dict(re.findall(r"^:(\w+):\s*(.*)$", m.group(2), re.M))
            key = (rel, opts.get("args", "").strip())
            if (REPO / rel).is_file() and key not in _STARTED:
                _STARTED[key] = pool.submit(run_example, REPO / rel,
                                            _expand_args(key[1], outdir))
        if found:
            with_examples.append(docname)
    # Read the pages that show examples last (the event allows reordering in place), so that
    # Sphinx reads every other page while the examples run instead of waiting for them.
    if isinstance(docnames, list):
        docnames[:] = [d for d in docnames if d not in with_examples] + with_examples
    pool.shutdown(wait=False)


class NumberAllEquations(SphinxTransform):
    """Number every display equation of a page in document order (see the module docstring).

    Runs after parsing and before ``PropagateTargets`` (260), which moves the inserted target's
    id onto the equation, as for a labelled equation.
    """

    default_priority = 250

    def apply(self, **kwargs) -> None:
        if not self.config.math_number_all:
            return
        domain = self.env.domains.math_domain
        docname = self.env.current_document.docname
        blocks = list(self.document.findall(nodes.math_block))
        for node in blocks:
            if node.get("label") or node.get("nowrap"):   # labelled, or amsmath starred
                continue
            seq = self.env.new_serialno("sphinx.ext.math#equations")
            node["label"] = f"{docname}:{seq}"
            domain.note_equation(docname, node["label"], location=node)
            target = nodes.target("", "", ids=[nodes.make_id("equation-" + node["label"])])
            self.document.note_explicit_target(target)
            node.parent.insert(node.parent.index(node), target)
        number = 0
        for node in blocks:
            label = node.get("label")
            if label and domain.equations.get(label, ("", 0))[0] == docname:
                number += 1
                node["number"] = number
                domain.equations[label] = (docname, number)


def setup(app):
    app.add_transform(NumberAllEquations)
    app.connect("env-before-read-docs", start_examples)
    # After numpydoc (priority 500), so the check sees the reST numpydoc produced.
    app.connect("autodoc-process-docstring", process_docstring, priority=600)
    app.add_directive("mct-generated", GeneratedDirective)
    app.add_directive("mct-run-example", RunExampleDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
