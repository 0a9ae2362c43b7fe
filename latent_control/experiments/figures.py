"""Optional figures: matplotlib is an extra (``pip install latent_control[plots]``)."""

from pathlib import Path


def maybe_pyplot():
    """
    Return ``matplotlib.pyplot`` with a file-only backend, or None if not installed.

    Experiments call this and skip their figures when it returns None, so the runtime
    never depends on matplotlib.
    """
    try:
        import matplotlib
    except ImportError:
        return None
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, directory, name):
    """
    Save ``fig`` as ``<directory>/<name>.png`` and close it.

    Returns
    -------
    str
        The written path.

    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f'{name}.png'
    fig.savefig(path, dpi=120, bbox_inches='tight')
    import matplotlib.pyplot as plt
    plt.close(fig)
    return str(path)
