"""No module under uadlib/ is over 600 lines: a file that grows past it has more than one job to split."""

from pathlib import Path

LIMIT = 600
PACKAGE = Path(__file__).resolve().parents[1] / "uadlib"


def test_no_module_is_over_the_limit():
    sizes = {
        p.relative_to(PACKAGE.parent).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
        for p in PACKAGE.rglob("*.py")
    }
    assert len(sizes) > 100  # the walk saw the package
    assert {name: n for name, n in sizes.items() if n > LIMIT} == {}
