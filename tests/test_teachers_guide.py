"""The teacher's guide answers every think-question of the lessons, and only questions that exist.

A think-question lives in a markdown cell headed "Question(s) to think about",
"To think about" or "Questions"; each numbered item of the cell (``1.``,
``2.`` at the start of a line) is one question, an unnumbered cell one
question. ``teachers/answers.md`` answers question ``k`` of lesson ``NN``,
asked in cell ``ID``, under a heading ``### LNN Qk (cell ID)``. A lesson that
gains a question without an answer fails here, as does an answer whose
question moved or went.

Also checked: the predict-then-verify cells (a markdown cell starting
``**Predict:**`` and the code cell after it, tagged ``verify``, which checks
the prediction with ``assert`` or prints it) number two to three per lesson.
That they run, and within a second each in fast mode, is
``tests/test_lessons.py``'s business.
"""

from __future__ import annotations

import pathlib
import re

import nbformat
import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
LESSONS = REPO / "lessons"
GUIDE = REPO / "teachers" / "answers.md"
LESSON_FILES = sorted(LESSONS.glob("[0-9][0-9]-*.ipynb"))

QUESTION_HEADING = re.compile(r"^#{2,4}\s*(questions?( to think about)?|to think about)\s*$", re.IGNORECASE)
NUMBERED_ITEM = re.compile(r"^(\d+)\.\s+\S", re.MULTILINE)
ANSWER_HEADING = re.compile(r"^### L(\d{2}) Q(\d+) \(cell ([\w-]+)\)\s*$", re.MULTILINE)
#: An answer shorter than this many words is a placeholder, not an answer.
MIN_WORDS = 40
PREDICT = re.compile(r"^\*\*Predict:\*\*")
PLACEHOLDERS = re.compile(r"\b(TODO|TBD|FIXME|XXX)\b|\.\.\.\s*$")


def think_questions(path: pathlib.Path) -> list[tuple[str, int, str]]:
    """``(lesson number, question number, cell id)`` of every think-question of one notebook."""
    lesson = path.name[:2]
    found = []
    for cell in nbformat.read(path, as_version=4).cells:
        lines = cell.source.strip().splitlines()
        if cell.cell_type != "markdown" or not lines or not QUESTION_HEADING.match(lines[0].strip()):
            continue
        numbers = [int(n) for n in NUMBERED_ITEM.findall(cell.source)] or [1]
        found += [(lesson, n, cell["id"]) for n in numbers]
    return found


def guide_answers(text: str) -> dict[tuple[str, int, str], str]:
    """The guide's answers by ``(lesson, question, cell id)``: the text up to the next heading."""
    answers = {}
    headings = list(ANSWER_HEADING.finditer(text))
    for here, after in zip(headings, headings[1:] + [None]):
        end = after.start() if after else len(text)
        body = re.split(r"^#{1,3} ", text[here.end() : end], flags=re.MULTILINE)[0]
        key = (here.group(1), int(here.group(2)), here.group(3))
        assert key not in answers, f"{GUIDE.name}: {key} answered twice"
        answers[key] = body.strip()
    return answers


def unanswered(questions, answers) -> list:
    return [q for q in questions if q not in answers]


ALL_QUESTIONS = [q for path in LESSON_FILES for q in think_questions(path)]


def test_the_lessons_ask_about_as_many_questions_as_issue_14_counted():
    """The parser finds the questions (issue 14 counted about 35; the lessons ask 46 today)."""
    per_lesson = {path.name[:2]: len(think_questions(path)) for path in LESSON_FILES}
    assert len(LESSON_FILES) == 12 and all(per_lesson.values()), per_lesson
    assert len(ALL_QUESTIONS) >= 35, per_lesson


def test_every_think_question_has_an_answer_in_the_guide():
    answers = guide_answers(GUIDE.read_text())
    missing = unanswered(ALL_QUESTIONS, answers)
    assert not missing, (
        f"{len(missing)} think-question(s) without an answer in {GUIDE.relative_to(REPO)}: "
        + ", ".join(f"lesson {l} question {n} (cell {c})" for l, n, c in missing)
        + "; add '### L<NN> Q<n> (cell <id>)' and the answer"
    )


def test_the_guide_answers_only_questions_that_exist():
    stale = sorted(set(guide_answers(GUIDE.read_text())) - set(ALL_QUESTIONS))
    assert not stale, f"{GUIDE.name} answers questions the lessons no longer ask (moved or renumbered?): {stale}"


@pytest.mark.parametrize("key", ALL_QUESTIONS, ids=lambda k: f"L{k[0]}-Q{k[1]}")
def test_every_answer_is_an_answer(key):
    body = guide_answers(GUIDE.read_text()).get(key, "")
    words = len(body.split())
    assert words >= MIN_WORDS, f"{key}: {words} words; an answer or teacher's note needs at least {MIN_WORDS}"
    assert not PLACEHOLDERS.search(body), f"{key}: looks like a placeholder: {body[:120]!r}"


def test_a_new_question_without_an_answer_is_found(tmp_path):
    """The check can fail: a lesson with one answered and one new question reports the new one only."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("# Lesson 12"),
        nbformat.v4.new_markdown_cell("## To think about\n\n1. First?\n2. Second, new?\n   (continued, not a question)"),
    ]
    nb.cells[1]["id"] = "abc123"
    path = tmp_path / "12-new-lesson.ipynb"
    nbformat.write(nb, path)
    questions = think_questions(path)
    assert questions == [("12", 1, "abc123"), ("12", 2, "abc123")]
    answers = guide_answers("### L12 Q1 (cell abc123)\n\n" + "word " * MIN_WORDS + "\n")
    assert unanswered(questions, answers) == [("12", 2, "abc123")]
@pytest.mark.parametrize("path", LESSON_FILES, ids=lambda p: p.stem)
def test_each_lesson_has_two_or_three_predict_then_verify_cells(path):
    cells = nbformat.read(path, as_version=4).cells
    pairs = [(cell, cells[i + 1] if i + 1 < len(cells) else None) for i, cell in enumerate(cells)
             if cell.cell_type == "markdown" and PREDICT.match(cell.source)]
    assert 2 <= len(pairs) <= 3, f"{path.name}: {len(pairs)} predict-then-verify cells"
    for predict, verify in pairs:
        assert verify is not None and verify.cell_type == "code", f"{path.name} cell {predict['id']}: no code cell verifies it"
        assert "verify" in verify.metadata.get("tags", []), f"{path.name} cell {verify['id']}: tag it 'verify' (timed by test_lessons)"
        assert re.search(r"\bassert\b|\bprint\(", verify.source), f"{path.name} cell {verify['id']}: assert or print the result"
