"""The `suspension-sil` command."""


def main(argv=None):
    raise SystemExit("not yet")
