"""The README quotes its measured times from the files it cites (docs/performance.md, the records in docs/benchmarks/,
the reference docs, models/README.md); every record is indexed, and every record cited exists.

A figure here is a number with a unit of time or a speed-up (us, ms, s, min, h, x): the figures that go stale when
the code gets faster. Each must be held by a file that its paragraph cites (a paragraph or table citing none takes
the sources of the closest paragraph above that cites one). The README may round a recorded figure (4.14 us quoted
as 4.1 us, 4,314 s as 72 min) but not quote one that its sources do not hold. The check cannot tell which of a
source's figures is meant: it catches a README figure that its source replaced, not one that another figure of the
source happens to match.
"""
import re

UNITS = r"(?:us|ms|s|min|h|x)"
NUMBER = r"\d[\d,]*(?:\.\d+)?"
# Seconds per unit; a speed-up is its own dimension.
SCALE = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0, "x": None}
# A number, a range a-b or a list a / b / c, then its unit; not part of a word, a version, a path, a date or a
# larger number.
FIGURE = re.compile(rf"(?<![\w.,/+-])({NUMBER}(?:(?:-| / ){NUMBER})*) ?({UNITS})(?![\w/])")
SOURCE = re.compile(r"[\w./-]+\.md")


def _value(text):
    return float(text.replace(",", ""))


def _decimals(text):
    return len(text.split(".")[1]) if "." in text else 0


def figures(text):
    """(line, number text, unit) for every figure in text, each end of a range and each member of a list apart."""
    out = []
    for m in FIGURE.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        for part in re.split(r"-| / ", m.group(1)):
            out.append((line, part, m.group(2)))
    return out


def held_by(texts):
    """Every recorded figure of the texts: {"time": seconds, "x": speed-ups}."""
    held = {"time": set(), "x": set()}
    for text in texts:
        for _, num, unit in figures(text):
            if unit == "x":
                held["x"].add(_value(num))
            else:
                held["time"].add(_value(num) * SCALE[unit])
    return held


def quoted_from(held, num, unit):
    """True when some held figure, in the quoted unit and rounded to the quoted digits, is the quoted number."""
    d = _decimals(num)
    q = _value(num)
    values = held["x"] if unit == "x" else {v / SCALE[unit] for v in held["time"]}
    return any(abs(round(v, d) - q) < 0.5 * 10 ** -(d + 3) for v in values)


def sources(src, paragraph):
    """The files a README paragraph cites (records by name, docs and models/README.md by path)."""
    found = []
    for m in SOURCE.finditer(paragraph):
        name = m.group(0)
        for path in (src / name, src / "docs" / name, src / "docs" / "benchmarks" / name):
            if path.is_file() and path != src / "README.md":
                if path not in found:
                    found.append(path)
                break
    return found


def unsourced_figures(src, readme):
    """README figures that no file cited by their paragraph holds, as 'README.md:LINE: FIGURE (SOURCES)'."""
    missing, line, cited, texts = [], 1, [], {}
    parts = re.split(r"(\n[ \t]*\n)", readme)  # paragraphs at even indices, the blank lines between at odd ones
    for i, paragraph in enumerate(parts):
        figs = figures(paragraph) if i % 2 == 0 else []
        if i % 2 == 0:
            cited = sources(src, paragraph) or cited
        if figs:
            for p in cited:
                if p not in texts:  # each source read once
                    texts[p] = p.read_text(encoding="utf-8")
            held = held_by(texts[p] for p in cited)
            for l, num, unit in figs:
                if not quoted_from(held, num, unit):
                    names = ", ".join(str(p.relative_to(src)) for p in cited) or "no source cited"
                    missing.append(f"README.md:{line + l - 1}: {num} {unit} ({names})")
        line += paragraph.count("\n")
    return missing


def test_the_figure_pattern_reads_ranges_and_lists_and_skips_dates_and_versions():
    got = figures("took 8.0-8.3 us, 2,435x, 19.6 / 70.8 / 148 ms, +0.76 1/s, 97.2%, at 10:48 UTC, 2026-12-24, -O3, "
                  "v1.2 s3\n26.6 min 4 h")
    assert [(n, u) for _, n, u in got] == [("8.0", "us"), ("8.3", "us"), ("2,435", "x"), ("19.6", "ms"),
                                           ("70.8", "ms"), ("148", "ms"), ("26.6", "min"), ("4", "h")]


def test_a_figure_is_quoted_from_a_source_when_it_rounds_to_one():
    held = held_by(["4.14 us, 19.9 us, 101x, 4,314 s wall"])
    assert quoted_from(held, "4.1", "us")
    assert quoted_from(held, "19.9", "us")
    assert quoted_from(held, "0.0199", "ms")
    assert quoted_from(held, "101", "x")
    assert quoted_from(held, "72", "min")
    assert not quoted_from(held, "4.2", "us")
    assert not quoted_from(held, "4.14", "ms")
    assert not quoted_from(held, "102", "x")
    assert not quoted_from(held, "101", "s")


def test_a_paragraph_is_checked_against_its_own_sources(src, tmp_path):
    (tmp_path / "docs" / "benchmarks").mkdir(parents=True)
    (tmp_path / "docs" / "benchmarks" / "2000-01-01-a.md").write_text("took 16.2 s\n")
    (tmp_path / "docs" / "b.md").write_text("took 3.5 ms\n")
    readme = ("The job took 16.2 s (`docs/benchmarks/2000-01-01-a.md`).\n\n| table | 16 s |\n\n"
              "A decision takes 3.5 ms (`docs/b.md`), the job 16.2 s.\n")
    assert unsourced_figures(tmp_path, readme) == ["README.md:5: 16.2 s (docs/b.md)"]


def test_every_figure_in_the_readme_is_in_its_sources(src):
    missing = unsourced_figures(src, (src / "README.md").read_text(encoding="utf-8"))
    assert not missing, "README figures that the files their paragraphs cite do not hold:\n" + "\n".join(missing)


def test_every_record_is_indexed_and_every_cited_record_exists(src):
    bench = src / "docs" / "benchmarks"
    index = (bench / "README.md").read_text(encoding="utf-8")
    records = {p.name for p in bench.glob("*.md") if p.name != "README.md"}
    unindexed = sorted(r for r in records if f"`{r}`" not in index)
    assert not unindexed, f"docs/benchmarks/README.md does not index: {', '.join(unindexed)}"
    cited = set()
    for f in [src / "README.md", src / "models" / "README.md", *sorted((src / "docs").glob("*.md"))]:
        text = f.read_text(encoding="utf-8")
        cited |= {(f.name, m) for m in re.findall(r"\b(20\d\d-\d\d-\d\d-[\w.-]+?\.md)\b", text)}
    absent = sorted(f"{where}: {name}" for where, name in cited if name not in records)
    assert not absent, "records cited but not in docs/benchmarks/:\n" + "\n".join(absent)


def test_the_readme_has_figures_to_check(src):
    # The checks above pass vacuously if the pattern stops matching the README's style.
    assert len(figures((src / "README.md").read_text(encoding="utf-8"))) >= 40
