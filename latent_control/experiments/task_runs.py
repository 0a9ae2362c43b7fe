"""
Shared plumbing of the experiments that run once per demonstration task.

The ``constraint-fraction`` and ``encoders`` subcommands (and the option set of
``table31``) follow one pattern: parse ``--tasks``, run one evaluation per task
(each returning a dict with ``'task'`` and, when figures are wanted, arrays under
``'_examples'``), draw one figure per task from those arrays, drop them and print
``{'experiment', 'quick', 'seed', ['figures'], 'tasks': {task: result}}``.
This module has no ``add_commands``: the CLI registers no subcommand for it.
"""

DEFAULT_TASKS = 'bimanual_arms,lwr_plane'


def add_standard_options(parser, *, quick_help):
    """
    Add the options every subcommand has: ``--quick``, ``--seed``, ``--json``, ``--figures``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    quick_help : str
        Help text of ``--quick`` (what the quick run shrinks).

    """
    parser.add_argument('--quick', action='store_true', help=quick_help)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--json', default=None, help='also write the result to this file')
    parser.add_argument('--figures', default=None, help='directory for PNG figures')


def seed_and_quick(args):
    """
    Read the standard ``--seed`` and ``--quick`` options (absent means 0 and False).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    seed : int
    quick : bool

    """
    return int(getattr(args, 'seed', 0) or 0), bool(getattr(args, 'quick', False))


def parse_tasks(text, allowed, default=DEFAULT_TASKS):
    """
    Split a comma-separated ``--tasks`` value and check every name.

    Parameters
    ----------
    text : str or None
        The option's value; None or empty means ``default``.
    allowed : collection of str
        Valid task names (shown as given in the error message).
    default : str
        Comma-separated tasks used when ``text`` is empty.

    Returns
    -------
    list of str
        The task names in the given order.

    Raises
    ------
    ValueError
        If a name is not in ``allowed``.

    """
    tasks = [t.strip() for t in (text or default).split(',') if t.strip()]
    for task in tasks:
        if task not in allowed:
            raise ValueError(f'tasks must be among {allowed}, got {task!r}')
    return tasks


def task_figures(results, directory, draw):
    """
    Draw and save one figure per task result that kept examples.

    Parameters
    ----------
    results : list of dict
        Per-task results; those with a non-empty ``'_examples'`` are drawn.
    directory : str
        Output directory of the PNG files.
    draw : callable
        ``draw(plt, result, examples) -> (figure, name)``; ``name`` is the file
        name without extension.

    Returns
    -------
    list of str
        Paths written (empty when matplotlib is missing).

    """
    from latent_control.experiments.figures import maybe_pyplot, save_figure
    plt = maybe_pyplot()
    if plt is None:
        return []
    paths = []
    for res in results:
        examples = res.get('_examples')
        if not examples:
            continue
        fig, name = draw(plt, res, examples)
        paths.append(save_figure(fig, directory, name))
    return paths


def task_report(experiment, results, args, draw):
    """
    Assemble the JSON result of a per-task experiment (figures first, if asked for).

    Parameters
    ----------
    experiment : str
        Subcommand name, stored under ``'experiment'``.
    results : list of dict
        Per-task results (each with ``'task'``); their ``'_examples'`` are removed.
    args : argparse.Namespace
        Parsed arguments (``seed``, ``quick``, ``figures``).
    draw : callable
        Figure of one task, see :func:`task_figures`.

    Returns
    -------
    dict
        ``experiment``, ``quick``, ``seed``, ``figures`` (with ``--figures``) and
        ``tasks`` (task name -> result).

    """
    seed, quick = seed_and_quick(args)
    out = {'experiment': experiment, 'quick': quick, 'seed': seed}
    if getattr(args, 'figures', None):
        out['figures'] = task_figures(results, args.figures, draw)
    for res in results:
        res.pop('_examples', None)
    out['tasks'] = {res['task']: res for res in results}
    return out
