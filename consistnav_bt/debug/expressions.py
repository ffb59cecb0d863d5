"""``--when`` expressions: a small, safe condition language over a snapshot's ticks.

Nothing is evaluated as Python: an expression is tokenised, parsed by a recursive-descent
parser into a predicate, checked against the snapshot (node names, keys and states must
exist; a near miss gets a did-you-mean) and then run on every tick.

Grammar::

    expr      := and_expr ("or" and_expr)*
    and_expr  := not_expr ("and" not_expr)*
    not_expr  := "not" not_expr | "(" expr ")" | condition
    condition := subject "changed"
               | subject OP literal
    subject   := "state" | "action" | "step" | "tick"      the tick's own fields
               | /a/blackboard/key                          a key, e.g. /exec/active
               | NodeName | "quoted node name"              a node of the tree
    OP        := "==" | "!=" | "<" | "<=" | ">" | ">="
    literal   := WORD | NUMBER | "quoted string" | true | false | null

Meaning:

=================================  ==============================================================
``state == VERIFY``                the executive state after the tick is VERIFY (one of the seven)
``state changed``                  the state differs from the previous tick's (never at tick 0)
``action == STOP``                 the action emitted this tick
``/act/action == STOP``            a key's value after the tick (its summary: strings and
                                   numbers compare as such, arrays and objects never equal)
``/exec/active changed``           the key was written with a new value at this tick
``/exec/active >= 0``              ordering works on numbers only (false otherwise)
``VerifiedStopGate == FAILURE``    a node of that name returned FAILURE this tick; statuses are
                                   SUCCESS, FAILURE, RUNNING, INVALID and NOT_TICKED; when
                                   several nodes share the name, any of them
``VerifiedStopGate changed``       the node's status differs from the previous tick's
``step >= 100``, ``tick == 3``     the step and the tick index
=================================  ==============================================================

Keywords (``and``, ``or``, ``not``, ``changed``, ``true``, ``false``, ``null``) are
case-insensitive. A bare name that is not a keyword or ``state``/``action``/``step``/``tick``
is a node name; quote a node whose name has spaces or is a keyword: ``"state" == FAILURE``.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from typing import Any, Callable

from consistnav_bt.algo import states
from consistnav_bt.debug import format as fmt
from consistnav_bt.debug.reader import MISSING, Snapshot, Tick
from consistnav_bt.errors import InputError
from consistnav_bt.task import ACTIONS

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<op>==|!=|<=|>=|<|>)
  | (?P<lparen>\()
  | (?P<rparen>\))
  | (?P<string>"(?:[^"\\]|\\.)*"|'(?:[^'\\]|\\.)*')
  | (?P<key>/[A-Za-z0-9_./-]*)
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![A-Za-z_]))
  | (?P<word>[A-Za-z_][A-Za-z0-9_.:-]*)
""", re.VERBOSE)

_KEYWORDS = {"and", "or", "not", "changed", "true", "false", "null"}

#: How deep ``not`` and parentheses may nest (the parser is recursive-descent; a limit keeps a
#: pathological expression an error message, not a RecursionError).
MAX_DEPTH = 64
_FIELDS = ("state", "action", "step", "tick")
STATUSES: tuple[str, ...] = ("SUCCESS", "FAILURE", "RUNNING", "INVALID", "NOT_TICKED")
_STATUS_CODE = {name: code for code, name in fmt.STATUS_NAMES.items()}


class ExpressionError(InputError):
    """A ``--when`` expression that does not parse or names nothing in the snapshot."""

    def __init__(self, expr: str, message: str, file: str | None = None, col: int | None = None):
        where = f" at column {col}" if col is not None else ""
        super().__init__(f"--when {expr!r}{where}: {message}", file=file, code="bad-expression")


@dataclass(frozen=True)
class Token:
    kind: str  # op, lparen, rparen, string, key, number, word, end
    text: str
    col: int  # 1-based

    @property
    def keyword(self) -> str | None:
        return self.text.lower() if self.kind == "word" and self.text.lower() in _KEYWORDS else None


@dataclass
class Context:
    """What a predicate sees at one tick: the tick, the previous tick and the folded values."""

    tick: Tick
    prev: Tick | None
    values: dict[str, Any]


Predicate = Callable[[Context], bool]


def tokenize(expr: str, file: str | None = None) -> list[Token]:
    """Split ``expr`` into tokens; raises :class:`ExpressionError` on a stray character."""
    out: list[Token] = []
    pos = 0
    while pos < len(expr):
        m = _TOKEN.match(expr, pos)
        if m is None:
            raise ExpressionError(expr, f"unexpected character {expr[pos]!r}; conditions look like "
                                        "'state == VERIFY' or '/exec/active changed'", file=file, col=pos + 1)
        kind = m.lastgroup
        if kind != "space":
            out.append(Token(kind, m.group(), pos + 1))
        pos = m.end()
    out.append(Token("end", "", len(expr) + 1))
    return out


def compile_when(expr: str, snapshot: Snapshot) -> Predicate:
    """Parse ``expr`` and check it against ``snapshot``; the predicate of one tick."""
    return _Parser(expr, snapshot).parse()


def matching_ticks(snapshot: Snapshot, expr: str) -> list[int]:
    """Indices of the ticks of ``snapshot`` where ``expr`` holds."""
    predicate = compile_when(expr, snapshot)
    values: dict[str, Any] = {}
    prev: Tick | None = None
    hits = []
    for tick in snapshot.ticks:
        values.update(tick.changed)
        for key in tick.removed:
            values.pop(key, None)
        if predicate(Context(tick=tick, prev=prev, values=values)):
            hits.append(tick.index)
        prev = tick
    return hits


class _Parser:
    def __init__(self, expr: str, snapshot: Snapshot):
        self.expr = expr
        self.snapshot = snapshot
        self.tokens = tokenize(expr, file=snapshot.path)
        self.i = 0
        self.depth = 0
        if len(self.tokens) == 1:
            raise self.error("the expression is empty; try 'state changed'", self.tokens[0])

    # -- helpers --------------------------------------------------------------------------
    def error(self, message: str, token: Token | None = None) -> ExpressionError:
        return ExpressionError(self.expr, message, file=self.snapshot.path,
                               col=token.col if token is not None else None)

    def peek(self) -> Token:
        return self.tokens[self.i]

    def take(self) -> Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    # -- grammar --------------------------------------------------------------------------
    def parse(self) -> Predicate:
        pred = self.or_expr()
        tok = self.peek()
        if tok.kind != "end":
            raise self.error(f"unexpected {tok.text!r}; join conditions with 'and' or 'or'", tok)
        return pred

    def or_expr(self) -> Predicate:
        parts = [self.and_expr()]
        while self.peek().keyword == "or":
            self.take()
            parts.append(self.and_expr())
        return parts[0] if len(parts) == 1 else (lambda ctx: any(p(ctx) for p in parts))

    def and_expr(self) -> Predicate:
        parts = [self.not_expr()]
        while self.peek().keyword == "and":
            self.take()
            parts.append(self.not_expr())
        return parts[0] if len(parts) == 1 else (lambda ctx: all(p(ctx) for p in parts))

    def not_expr(self) -> Predicate:
        tok = self.peek()
        if tok.keyword == "not" or tok.kind == "lparen":
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise self.error(f"'not' and parentheses nest more than {MAX_DEPTH} deep here; "
                                 f"write a flatter expression", tok)
            try:
                return self._nested(tok)
            finally:
                self.depth -= 1
        return self.condition()

    def _nested(self, tok: Token) -> Predicate:
        """``not X`` or ``( X )``, one level deeper."""
        self.take()
        if tok.keyword == "not":
            inner = self.not_expr()
            return lambda ctx: not inner(ctx)
        inner = self.or_expr()
        close = self.take()
        if close.kind != "rparen":
            raise self.error(f"expected ')' to close the '(' at column {tok.col}", close)
        return inner

    def condition(self) -> Predicate:
        subject = self.take()
        if subject.kind == "end":
            raise self.error("the expression ends where a condition should start, e.g. 'state changed'", subject)
        if subject.kind in ("op", "rparen", "number") or subject.keyword is not None:
            raise self.error(f"expected a subject (state, action, step, tick, a /key or a node name), "
                             f"found {subject.text!r}", subject)
        after = self.take()
        if after.keyword == "changed":
            return self.changed(subject)
        if after.kind != "op":
            found = "the end" if after.kind == "end" else repr(after.text)
            raise self.error(f"expected 'changed' or a comparison (==, !=, <, <=, >, >=) after "
                             f"{subject.text!r}, found {found}", after)
        literal = self.take()
        if literal.kind not in ("word", "number", "string") or literal.keyword in ("and", "or", "not", "changed"):
            found = "the end" if literal.kind == "end" else repr(literal.text)
            raise self.error(f"expected a value after {after.text!r}, found {found}", literal)
        return self.compare(subject, after, literal)

    # -- subjects -------------------------------------------------------------------------
    def subject_kind(self, subject: Token) -> str:
        if subject.kind == "key":
            return "key"
        if subject.kind == "word" and subject.text in _FIELDS:
            return subject.text
        return "node"

    def node_ids(self, subject: Token) -> list[int]:
        name = _unquote(subject.text) if subject.kind == "string" else subject.text
        ids = self.snapshot.node_ids(name)
        if not ids:
            raise self.error(f"no node named {name!r} in the tree of this snapshot" +
                             _did_you_mean(name, self.snapshot.node_names()) +
                             "; `consistnav-bt replay FILE --tick 0` lists the nodes", subject)
        return ids

    def key(self, subject: Token) -> str:
        key = subject.text.rstrip("/")
        if key not in self.snapshot.keys():
            raise self.error(f"the key {key!r} is never recorded in this snapshot" +
                             _did_you_mean(key, self.snapshot.keys()), subject)
        return key

    def changed(self, subject: Token) -> Predicate:
        kind = self.subject_kind(subject)
        if kind == "state":
            return lambda ctx: ctx.prev is not None and ctx.tick.state != ctx.prev.state
        if kind == "action":
            return lambda ctx: ctx.prev is not None and ctx.tick.action != ctx.prev.action
        if kind == "key":
            key = self.key(subject)
            return lambda ctx: ctx.prev is not None and (key in ctx.tick.changed or key in ctx.tick.removed)
        if kind == "node":
            ids = self.node_ids(subject)
            return lambda ctx: ctx.prev is not None and any(ctx.tick.status[i] != ctx.prev.status[i] for i in ids)
        raise self.error(f"'{kind} changed' holds at every tick; compare it instead, e.g. '{kind} >= 10'", subject)

    def compare(self, subject: Token, op: Token, literal: Token) -> Predicate:
        kind = self.subject_kind(subject)
        value = _literal(literal)
        if kind == "node":
            ids = self.node_ids(subject)
            status = str(value).upper()
            if op.text not in ("==", "!=") or status not in STATUSES:
                raise self.error(f"a node is compared with == or != to one of {', '.join(STATUSES)}"
                                 + _did_you_mean(str(value).upper(), STATUSES), literal)
            code = _STATUS_CODE[status]
            if op.text == "==":
                return lambda ctx: any(ctx.tick.status[i] == code for i in ids)
            return lambda ctx: all(ctx.tick.status[i] != code for i in ids)
        if kind == "state":
            self.check_choice(op, literal, value, states.STATES, "state")
            return _comparison(op.text, value, lambda ctx: ctx.tick.state)
        if kind == "action":
            self.check_choice(op, literal, value, ACTIONS + (None,), "action")
            return _comparison(op.text, value, lambda ctx: ctx.tick.action)
        if kind in ("step", "tick"):
            if not _is_number(value):
                raise self.error(f"'{kind}' is compared with a number, e.g. '{kind} >= 10'", literal)
            getter = (lambda ctx: ctx.tick.step) if kind == "step" else (lambda ctx: ctx.tick.index)
            return _comparison(op.text, value, getter)
        key = self.key(subject)
        if op.text not in ("==", "!=") and not _is_number(value):
            raise self.error(f"{op.text} compares numbers; use == or != for {literal.text!r}", literal)
        return _comparison(op.text, value, lambda ctx: ctx.values.get(key, MISSING))

    def check_choice(self, op: Token, literal: Token, value: Any, choices: tuple, what: str) -> None:
        if op.text not in ("==", "!="):
            raise self.error(f"the {what} is compared with == or !=", op)
        if value not in choices:
            names = [c for c in choices if c is not None]
            raise self.error(f"{literal.text!r} is not a{'n' if what[0] in 'aeiou' else ''} {what}" +
                             _did_you_mean(str(value).upper(), names) + f" ({', '.join(names)})", literal)


def _comparison(op: str, expected: Any, getter: Callable[[Context], Any]) -> Predicate:
    if op == "==":
        return lambda ctx: values_equal(getter(ctx), expected)
    if op == "!=":
        return lambda ctx: not values_equal(getter(ctx), expected)
    order = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
             ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}[op]

    def ordered(ctx: Context) -> bool:
        actual = getter(ctx)
        return _is_number(actual) and order(actual, expected)
    return ordered


def values_equal(actual: Any, expected: Any) -> bool:
    """Equality of a recorded summary and a literal: numbers as numbers, no bool/int mixing."""
    if actual is MISSING:
        return False
    if isinstance(actual, bool) or isinstance(expected, bool):
        return isinstance(actual, bool) and isinstance(expected, bool) and actual == expected
    if _is_number(actual) and _is_number(expected):
        return actual == expected
    if isinstance(actual, str) and isinstance(expected, str):
        return actual == expected
    return actual is None and expected is None


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _literal(tok: Token) -> Any:
    if tok.kind == "number":
        text = tok.text
        return float(text) if any(c in text for c in ".eE") else int(text)
    if tok.kind == "string":
        return _unquote(tok.text)
    lowered = tok.text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered == "null":
        return None
    return tok.text


def _unquote(text: str) -> str:
    body = text[1:-1]
    return re.sub(r"\\(.)", r"\1", body)


def _did_you_mean(word: str, choices: Any) -> str:
    close = difflib.get_close_matches(word, [str(c) for c in choices], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
