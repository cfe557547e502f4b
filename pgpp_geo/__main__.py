"""``python -m pgpp_geo``: the ``pgpp`` command."""

from pgpp_geo.cli import run

if __name__ == "__main__":
    run()
