"""What race_table.py and sim_tour.py share: the model files named on
their command lines, and the release build they drive them with."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAINER = os.path.join(ROOT, "target", "release", "trainer")


def named_models(prog, specs, folders, tag_folders):
    """(name, path) for each --model NAME=FILE and each FOLDER/*.model (named
    by its file, after its run folder's name with tag_folders); exits with a
    clear message on a missing file or folder, or when there is none."""
    models = []
    for spec in specs:
        name, _, path = spec.partition("=")
        if not path or not os.path.exists(path):
            sys.exit(f"{prog}: --model {spec!r}: give NAME=FILE of an existing model file")
        models.append((name, path))
    for folder in folders:
        if not os.path.isdir(folder):
            sys.exit(f"{prog}: --models-from {folder!r}: not a folder")
        tag = ""
        if tag_folders:
            # runs/NAME/snapshots is named by NAME.
            path = os.path.abspath(folder)
            tag = os.path.basename(os.path.dirname(path) if os.path.basename(path) == "snapshots" else path) + "/"
        models += [(tag + f[:-len(".model")], os.path.join(folder, f)) for f in sorted(os.listdir(folder)) if f.endswith(".model")]
    if not models:
        sys.exit(f"{prog}: give at least one --model NAME=FILE or a --models-from folder with model files")
    return models


def build(packages):
    """Builds the packages (release) and returns the environment to run them
    in: the trainer links libtorch from the project's .venv (`make setup`),
    as the Makefile builds it."""
    venv = os.path.join(ROOT, ".venv")
    env = dict(os.environ, VIRTUAL_ENV=venv, LIBTORCH=os.path.join(venv, "libtorch"),
               PATH=os.path.join(venv, "bin") + os.pathsep + os.environ.get("PATH", ""))
    # torch-sys would try it first, and a CPU-only torch does not import.
    env.pop("LIBTORCH_USE_PYTORCH", None)
    cmd = ["cargo", "build", "-q", "--release"] + [arg for p in packages for arg in ("-p", p)]
    subprocess.run(cmd, check=True, cwd=ROOT, env=env)
    return env
