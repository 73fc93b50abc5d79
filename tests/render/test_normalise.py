"""Model text PRISM accepts and Storm's parser does not, rewritten keeping line numbers."""

from __future__ import annotations

import pytest

from generator.render.normalise import ModelTextError, mask_comments_and_strings, normalise_model_text

MODULE = "module m\n  x : [0..1] init 0;\n  [] true -> true;\nendmodule\n"


def test_missing_keyword_is_an_mdp() -> None:
    n = normalise_model_text("// c\nconst int N = 1;\n" + MODULE)
    assert n.text.startswith("// c\nmdp const int N = 1;") and n.changes


def test_keyword_after_a_constant_moves_to_the_front() -> None:
    text = "const int N = 1;\ndtmc\n" + MODULE
    n = normalise_model_text(text)
    assert n.text.split()[0] == "dtmc" and n.text.count("\n") == text.count("\n")
    assert normalise_model_text("dtmc\n" + MODULE).changes == ()


def test_constants_in_dependency_order_and_cycles() -> None:
    text = "dtmc\nconst double slot = 2*sigma;\nconst double sigma = 0.25;\n" + MODULE
    n = normalise_model_text(text)
    lines = n.text.splitlines()
    assert lines[1] == "const double sigma = 0.25;" and lines[2] == "const double slot = 2*sigma;"
    with pytest.raises(ModelTextError, match=r"m\.pm:2: cyclic dependency .* a -> b -> a"):
        normalise_model_text("dtmc\nconst int a = b;\nconst int b = a;\n" + MODULE, path="m.pm")


def test_observables_move_before_the_first_module_and_type_override() -> None:
    text = "pomdp\n" + MODULE + "observables x endobservables\n"
    n = normalise_model_text(text)
    assert n.text.index("observables") < n.text.index("module") and n.text.count("\n") == text.count("\n")
    assert normalise_model_text("dtmc\n" + MODULE, model_type="ctmc").text.split()[0] == "ctmc"


@pytest.mark.parametrize(
    "text,masked",
    [
        ('x // a "q\ny', "x " + " " * 7 + "\ny"),  # a quote inside a comment opens no string
        ('"a // b" // c', '"' + " " * 6 + '"' + " " * 5),  # // inside a string is no comment
        ('p "s\nt" q', 'p "' + " " * 3 + '" q'),  # a string's newline is blanked too
        ('a "open', 'a "   n'),  # a string left open keeps the last character
        ('a "', 'a "'),
        ("", ""),
        ('"" //', '""   '),
    ],
)
def test_mask_comments_and_strings(text: str, masked: str) -> None:
    assert mask_comments_and_strings(text) == masked and len(masked) == len(text)
