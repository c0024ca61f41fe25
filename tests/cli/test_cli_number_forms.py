"""One number parser for every path (issue 23, section 3): the same forms, the same decision.

Every command-line option that takes a number, scenario keys and campaign keys are fed the
same list of forms. A form the parser refuses for the parameter's kind (a real number or an
integer) is refused on every path, at the command line with exit code 2 and one line naming
the parameter, the value and the rule; a form it accepts is never refused for its form (a
probe value of that form is refused by the parameter's own range rule, which shows that it
got past the parser without starting any work).
"""

from __future__ import annotations

import pytest

from imdob.cli import main
from imdob.scenario.expressions import INTEGER_RULE, NUMBER_RULE, parse_expression, parse_integer

#: Each form: (text, refused as a real number, refused as an integer).
FORMS = [
    ("1_000", True, True),
    ("0x10", True, True),
    ("0b1010", True, True),
    ("0o17", True, True),
    ("1e3", False, True),
    ("pi/2", False, True),
    ("inf", True, True),
    ("nan", True, True),
    ("-0", False, False),
    ("1.5", False, True),
    ("1e400", True, True),
    ("9" * 30, False, False),
]
#: What a refusal for the form says (the rule), by where the number came from.
FORM_RULES = (
    NUMBER_RULE,
    INTEGER_RULE,
    "in decimal digits (not 0x10",  # a TOML file's 0x10, 1_000
    "must be finite, got",  # inf, nan, 1e400 read as numbers
    "must be representable as a double",  # 1e400 as text
    "must contain only finite numbers",  # inf in a list of complex numbers
)


def test_the_parser_decides_by_form_alone():
    """The table above is what the one parser decides."""
    for text, refused_real, refused_integer in FORMS:
        for parse, refused in ((parse_expression, refused_real), (parse_integer, refused_integer)):
            try:
                parse("x", text)
            except ValueError as exc:
                assert refused, (parse.__name__, text, str(exc))
                assert str(exc).startswith("x must be ") and "\n" not in str(exc)
            else:
                assert not refused, (parse.__name__, text)


def neg(text: str) -> str:
    """The negative of an accepted real form (refused by a ``> 0`` or ``>= 0`` rule)."""
    return f"-({text})"


def same(text: str) -> str:
    return text


#: Command-line paths: (kind, argv with {} for the value, a probe of an accepted form that the
#: parameter's own range rule, or a later option, refuses before any work).
CLI_PATHS = [
    ("real", ["poles", "--sigma={}"], neg),
    ("real", ["poles", "--frequencies=0,{}"], neg),
    ("real", ["poles", "--symbolic", "--frequencies=0,{}"], neg),
    ("real", ["poles", "--alpha-poles=-1,-1,-1,-1,-1,-1,{}"], same),
    ("real", ["lmi", "--mu={}"], neg),
    ("real", ["lmi", "--time-limit={}"], neg),
    ("real", ["loop", "--m-bar={}"], neg),
    ("real", ["loop", "--configuration=0,{}", "--joint=1"], same),
    ("real", ["simulate", "--sigma={}"], neg),
    ("real", ["simulate", "--max-seconds={}"], neg),
    ("real", ["simulate", "--atol={}"], neg),
    ("real", ["report", "--max-seconds={}"], neg),
    ("real", ["digital", "--sample-rate={}"], neg),
    ("real", ["digital", "--chen-c={}"], neg),
    ("integer", ["lmi", "--samples={}"], same),
    ("integer", ["lmi", "--dense={}"], same),
    ("integer", ["loop", "--m-bar=1", "--joint={}"], same),
    ("integer", ["digital", "--m-bar=1", "--joint={}"], same),
    ("integer", ["digital", "--noise-seed={}", "--t-final=1"], same),
    ("integer", ["digital", "--delay={}", "--t-final=1"], same),
    ("integer", ["campaign", "nofile.toml", "--out=o", "--workers={}"], same),
]


def _refusal(capsys, argv: list[str]) -> str:
    """Run the command, expecting exit code 2 and one line on stderr; the line."""
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("imdob: error: "), err
    return err


def _refused(kind: str, refused_real: bool, refused_integer: bool) -> bool:
    return refused_real if kind == "real" else refused_integer


@pytest.mark.parametrize(
    "kind, argv, probe", CLI_PATHS, ids=[" ".join(argv) for _, argv, _ in CLI_PATHS]
)
def test_every_option_decides_every_form_alike(kind, argv, probe, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    option = next(a for a in argv if "{}" in a).split("=")[0]
    label = option.lstrip("-").replace("-", "_")
    for text, *refused in FORMS:
        if _refused(kind, *refused):
            err = _refusal(capsys, [a.format(text) for a in argv])
            assert option in err or label in err, err
            assert any(rule in err for rule in FORM_RULES) and repr(text) in err, err
        else:
            err = _refusal(capsys, [a.format(probe(text)) for a in argv])
            assert not any(rule in err for rule in FORM_RULES), err


#: Scenario keys: (kind, table, key, a value refused by the key's range rule).
SCENARIO_KEYS = [
    ("real", "observer.internal_model", "mu", "-1"),
    ("real", "plant.actual", "m1", "-1"),
    ("integer", "simulation", "samples", "1"),
    ("integer", "digital", "noise_seed", "-1"),
]


def _spellings(text: str) -> list[str]:
    """A form in a TOML file: bare where TOML reads it as a number, and as a string."""
    return [f'"{text}"'] if text == "pi/2" else [text, f'"{text}"']


@pytest.mark.parametrize("kind, table, key, probe", SCENARIO_KEYS)
def test_scenario_keys_decide_every_form_alike(kind, table, key, probe, capsys, tmp_path):
    """TOML's own forms (``0x10``, ``1_000``: integers to TOML) and the same text in strings
    get the command line's decision."""
    path = tmp_path / "s.toml"
    argv = ["poles", "--scenario", str(path)]
    for text, *refused in FORMS:
        if not _refused(kind, *refused):
            continue
        for value in _spellings(text):
            path.write_text(f"[{table}]\n{key} = {value}\n")
            err = _refusal(capsys, argv)
            assert f"{table}.{key}" in err and any(r in err for r in FORM_RULES), err
    path.write_text(f"[{table}]\n{key} = {probe}\n")
    err = _refusal(capsys, argv)
    assert f"{table}.{key}" in err and not any(r in err for r in FORM_RULES), err


#: Campaign keys: (kind, the file with {} for the value, the key named, a value refused by
#: the key's own rule).
CAMPAIGN_KEYS = [
    ("integer", "seed = {}\n[grid]\nsigma = [0.1]\n", "seed", "-1"),
    ("integer", "samples = {}\n[grid]\nsigma = [0.1]\n", "samples", "-1"),
    ("integer", "[grid]\nsigma = {{ low = 0.01, high = 0.1, num = {} }}\n", "num", "1"),
    ("real", "[grid]\nsigma = {{ low = {}, high = 0.1, num = 2 }}\n", "low", "0.5"),
    ("real", "[grid]\nsigma = [{}]\n", "sigma", "-1"),
    ("integer", '[grid]\n"simulation.samples" = [{}]\n', "simulation.samples", "1"),
]


@pytest.mark.parametrize("kind, template, key, probe", CAMPAIGN_KEYS)
def test_campaign_keys_decide_every_form_alike(kind, template, key, probe, capsys, tmp_path):
    path = tmp_path / "c.toml"
    argv = ["campaign", str(path), "--out", str(tmp_path / "out")]
    for text, *refused in FORMS:
        if not _refused(kind, *refused):
            continue
        for value in _spellings(text):
            path.write_text(template.format(value))
            err = _refusal(capsys, argv)
            assert key in err and any(rule in err for rule in FORM_RULES), err
    path.write_text(template.format(probe))
    err = _refusal(capsys, argv)
    assert key in err and not any(rule in err for rule in FORM_RULES), err
