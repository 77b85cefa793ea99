"""``python -m tmo.study``: the ``tmo study`` command."""

from tmo.study.command import main

if __name__ == "__main__":
    main()
