#!/usr/bin/env python3
"""Every key of docs/scenes.md's tables ("## Keys") against the grainflow program.

The tables are the source: this script parses each row (key path, type,
default, range), builds a small valid scene around it from tests/app/tiny.json
(the row's silo, or a disc fill for `particles.sizes`), and checks

  * the type: a value of the wrong JSON type exits 2 from `validate` and from
    `run` (which writes nothing), with a message naming the key path and the
    value;
  * the range: for every condition of the range column (separated by ';'),
    a value just outside it exits 2 the same way; a closed end itself, and a
    value just inside a relation, is not refused by it (the scene is read to
    its end, where an unknown probe key stops it before any work);
  * the default: the scene without the key, through `validate`, prints the
    documented value (its standard output is the scene with every default
    filled in);
  * completeness: every key `validate` fills in, in every silo and size
    distribution, is a row of the tables, and every row is a key it fills in.

A condition the script does not understand (a new row's prose) is a failure
naming it: the tables and this script change together. Bounds are numbers or
expressions of the scene's own values (dt, time, half_width, ...), which the
script evaluates from the printed scene.

Usage: keys_table.py GRAINFLOW DOCS_SCENES_MD TINY_JSON WORK_DIR
"""
import copy
import json
import math
import pathlib
import re
import shutil
import subprocess
import sys
import time

GF = str(pathlib.Path(sys.argv[1]).resolve())
DOCS, TINY, WORK = (pathlib.Path(a).resolve() for a in sys.argv[2:5])
failures = []
counts = {"validate": 0, "run": 0, "checks": 0}


def check(cond, what):
    counts["checks"] += 1
    if not cond:
        failures.append(what)
        print("FAIL:", what)
    return cond


# ---- the tables ------------------------------------------------------------------------

SILOS = ("lateral", "base_orifices", "hopper")
TYPES = ("number", "whole number", "true/false", "name", "string", "array", "object", 'number or "auto"')


class Key:
    def __init__(self, path, row):
        self.path = path  # tokens: names and 0 (the first element of an array)
        self.type, self.unit = row["type"], row["unit"]
        self.default, self.range, self.meaning = row["default"], row["range"], row["meaning"]
        self.s = dotted(path)
        self.leaf = path[-1]
        self.parent = dotted(path[:-1])

    def __repr__(self):
        return self.s


def dotted(path):
    out = ""
    for t in path:
        out += f"[{t}]" if isinstance(t, int) else ("." if out else "") + t
    return out


def tokens(s):
    out = []
    for part in s.split("."):
        if part.endswith("[]"):
            out += [part[:-2], 0]
        elif part:
            out.append(part)
    return out


def parse_tables(text):
    start = text.index("\n## Keys\n")
    end = text.index("\n## ", start + 5)
    keys, prefixes, header = [], None, None
    for line in text[start:end].splitlines():
        if line.startswith("### "):
            prefixes = re.findall(r"`([^`]+)`", line) or [""]
            header = None
            continue
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
            check(header == ["key", "type", "unit", "default", "range", "meaning"],
                  f"docs/scenes.md: a key table under {prefixes} has the columns {header}")
            continue
        if all(set(c) <= {"-"} for c in cells):
            continue
        row = dict(zip(header, cells))
        check(row["type"] in TYPES, f"docs/scenes.md: the type '{row['type']}' of {row['key']} is not one of {TYPES}")
        names = [n.strip() for n in row["key"].strip("`").split(",")]
        first = tokens(names[0])
        for prefix in prefixes:
            for n in names:
                p = tokens(prefix) + (first if n == names[0] else first[:-1] + tokens(n))
                keys.append(Key(p, row))
    return keys


# ---- scenes --------------------------------------------------------------------------

TINY_J = json.loads(TINY.read_text())
GEOMETRY = {  # each silo small enough for a fill of 600 bodies in a fraction of a second
    # lateral: W > 15 and half_width > 22.5 for the study's regions, and walls above region C (y 60 to 70)
    "lateral": {"silo": "lateral", "half_width": 25, "W": 16, "bottom": 0.5},
    "base_orifices": {"silo": "base_orifices", "half_width": 30, "W": 4, "L": 2},
    "hopper": {"silo": "hopper", "half_width": 12, "W": 4},
}


def scene(silo="lateral", sizes=None):
    """tiny.json in `silo` with 600 bodies; sizes: a disc fill of that distribution (spread 0.1)."""
    s = copy.deepcopy(TINY_J)
    s.pop("$comment", None)
    s["geometry"] = dict(GEOMETRY[silo])
    s["particles"]["N"] = 600
    if sizes:
        s["particles"]["X_db"] = 0
        del s["observers"]["order_parameter"]  # (of dumbbells)
        if sizes != "mono":
            s["particles"]["sizes"] = {"distribution": sizes, "spread": 0.1}
    return s


def context_of(key, clause_prefix=None):
    """The (silo, sizes) a key or a condition is checked in."""
    silo, sizes = "lateral", None
    m = re.match(r"(\w+):", key.meaning)
    if m and m.group(1) in SILOS:
        silo = m.group(1)
    if key.s.startswith("particles.sizes"):
        sizes = m.group(1) if m and m.group(1) in ("uniform", "gaussian") else "mono"
    if clause_prefix in SILOS:
        silo = clause_prefix
    elif clause_prefix in ("uniform", "gaussian", "mono"):
        sizes = clause_prefix
    return silo, sizes


def get(j, path):
    for t in path:
        j = j[t]
    return j


def has(j, path):
    try:
        get(j, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def put(j, path, value):
    for t in path[:-1]:
        if isinstance(t, str) and t not in j:
            j[t] = {}
        j = j[t]
    j[path[-1]] = value


def remove(j, path):
    if has(j, path[:-1]) and isinstance(get(j, path[:-1]), dict):
        get(j, path[:-1]).pop(path[-1], None)


serial = [0]


def program(cmd, sc):
    """Runs `grainflow validate` or `grainflow run` on the scene; (process, the run folder)."""
    serial[0] += 1
    f = WORK / f"s{serial[0]}.json"
    f.write_text(json.dumps(sc))
    out = WORK / f"out{serial[0]}"
    args = [GF, cmd, str(f)] + (["--out", str(out)] if cmd == "run" else [])
    counts[cmd] += 1
    p = subprocess.run(args, cwd=WORK, capture_output=True, text=True, timeout=60)
    return p, out


echoes = {}


def echo_of(sc):
    """The scene as `validate` fills it in (cached)."""
    k = json.dumps(sc, sort_keys=True)
    if k not in echoes:
        p, _ = program("validate", sc)
        if not check(p.returncode == 0, f"the context scene {k} does not validate: {p.stderr.strip()}"):
            echoes[k] = None
        else:
            echoes[k] = json.loads(p.stdout)
    return echoes[k]


# ---- values and messages ----------------------------------------------------------------

NUMBER = r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"


def show(v):
    return json.dumps(v)


def names(msg, key, value):
    """Whether the message names the key (its path, or its parent's and its own name) and the value."""
    if key.parent and key.parent not in msg:
        return False
    leaf = re.escape(str(key.leaf))
    if isinstance(value, bool):
        return re.search(rf"(?<![\w]){leaf} = {str(value).lower()}\b", msg) is not None
    if isinstance(value, str):
        return f'{key.leaf} = {json.dumps(value)}' in msg
    if isinstance(value, (int, float)):
        for m in re.finditer(rf"(?<![\w]){leaf} = ({NUMBER})", msg):
            t = m.group(1)
            if isinstance(value, int) and re.fullmatch(r"-?\d+", t):
                if int(t) == value:
                    return True
            elif float(t) == float(value):
                return True
        return False
    return key.s in msg  # an array or object: its path


def refused(key, sc, value, what, fragments=(), by_path=False):
    """Both commands exit 2, name the key and the value (or the path) and every fragment; run writes nothing."""
    for cmd in ("validate", "run"):
        p, out = program(cmd, sc)
        msg = p.stderr
        named = key.s in msg if by_path else names(msg, key, value)
        ok = p.returncode == 2 and named and all(f in msg for f in fragments)
        check(ok, f"{key.s} = {show(value)} ({what}): `{cmd}` should exit 2 naming the key and the value"
                  f"{' and ' + repr(list(fragments)) if fragments else ''}; got exit {p.returncode}: {msg.strip()[-600:]}")
        if cmd == "run":
            check(not out.exists(), f"{key.s} = {show(value)} ({what}): `run` wrote {out}")


probe_hits = {"read to the end": 0, "refused for another reason": 0}


def accepted(key, sc, value, what):
    """The value passes the key's checks: the scene is read to its end (an
    unknown top-level key, the reader's last check, stops it there) or is
    refused for something that does not name this key and value."""
    sc = copy.deepcopy(sc)
    sc["zz_probe"] = 1
    p, _ = program("validate", sc)
    msg = p.stderr
    reached = "zz_probe: unknown key" in msg
    probe_hits["read to the end" if reached else "refused for another reason"] += 1
    check(p.returncode == 2 and (reached or not names(msg, key, value)),
          f"{key.s} = {show(value)} ({what}) should pass its own checks; got exit {p.returncode}: {msg.strip()[-600:]}")


# ---- expressions of the scene's values -----------------------------------------------------

FUNCTIONS = {"max": max, "min": min, "floor": math.floor, "sqrt": math.sqrt}


def python_expr(text):
    """'L/2 + W', '2 half_width', '1 - cutoff spread', '2^53', 'max(2, 0.2 time)' as Python."""
    toks = re.findall(r"\d+\.?\d*(?:[eE][+-]?\d+)?|\w+|\S", text)
    out, prev = [], None
    for t in toks:
        is_operand_start = re.fullmatch(r"\w+", t) is not None or t == "("
        prev_operand_end = prev is not None and (re.fullmatch(r"\w+|\d\S*", prev) or prev == ")") and prev not in FUNCTIONS
        if is_operand_start and prev_operand_end:
            out.append("*")
        out.append("**" if t == "^" else t)
        prev = t
    return " ".join(out)


def env_of(echo, key):
    """Names a condition may use: the key's siblings, then the scene's dt, time and geometry."""
    env = {}
    env["dt"] = echo["dt"]
    env["time"] = echo["phases"]["discharge"]["time"]
    for sec in ("geometry", "particles"):
        for k, v in echo[sec].items():
            if not isinstance(v, dict):
                env[k] = v
    sib = get(echo, key.path[:-1]) if has(echo, key.path[:-1]) else {}
    if isinstance(sib, dict):
        for k, v in sib.items():
            if not isinstance(v, (dict, list)):
                env[k] = v
    if env.get("fit_from") == "auto" or key.s.startswith("phases.discharge"):
        ff = echo["phases"]["discharge"]["fit_from"]
        env["fit_from"] = evaluate(AUTO_FIT_FROM[0], env) if ff == "auto" else ff
    return env


AUTO_FIT_FROM = [None]  # the documented formula of fit_from's "auto", from the table


def evaluate(text, env):
    return eval(python_expr(text), {"__builtins__": {}}, {**FUNCTIONS, **env})


# ---- the range column ------------------------------------------------------------------------

INTERVAL = re.compile(r"^([\[(])\s*(.+?)\s*,\s*(.+?)\s*([\])])$")
COMPARE = re.compile(r"^(>=|<=|>|<)\s*(.+)$")
RELATION = re.compile(r"^(.+?)\s*(>=|<=|>|<)\s*(.+)$")
CHOICES = re.compile(r"^`[^`]+`(?:,\s*`[^`]+`)*$")


def bounds_of(clause):
    """[(bound expr, 'lo'|'hi', open)] of an interval or a comparison, or None."""
    m = INTERVAL.match(clause)
    if m:
        return [(m.group(2), "lo", m.group(1) == "("), (m.group(3), "hi", m.group(4) == ")")]
    m = COMPARE.match(clause)
    if m:
        op, b = m.group(1), m.group(2)
        return [(b, "lo" if op[0] == ">" else "hi", len(op) == 1)]
    return None


def split_clause(clause):
    """(context prefix, the condition, an exception value 'or V', a trailing comment removed)."""
    prefix = None
    m = re.match(r"^(lateral|base_orifices|hopper|uniform|gaussian|mono): (.+)$", clause)
    if m:
        prefix, clause = m.group(1), m.group(2)
    exception = None
    m = re.match(r"^(.+), or (\S+)$", clause)
    if m and bounds_of(m.group(1)):
        clause, exception = m.group(1), json.loads(m.group(2))
    m = re.match(r"^(.+?)\s+\([^()]*\)$", clause)
    if m and bounds_of(m.group(1)):
        clause = m.group(1)
    return prefix, clause, exception


def outside(key, b, side, is_open):
    """A value just outside a bound (the bound itself when it is open)."""
    if key.type == "whole number":
        b = int(b)
        return b if is_open else (b - 1 if side == "lo" else b + 1)
    if is_open:
        return b
    step = abs(b) * 1e-6 if b != 0 else 1e-6  # just outside: a millionth of the bound
    return b - step if side == "lo" else b + step


def primary_ok(key, clauses, env, x):
    """Whether x is inside every interval and comparison of the row (the relations aside)."""
    for prefix, c, exception in clauses:
        if exception is not None and x == exception:
            continue
        bs = bounds_of(c)
        if not bs:
            continue
        for expr, side, is_open in bs:
            b = evaluate(expr, env)
            if side == "lo" and (x < b or (is_open and x == b)):
                return False
            if side == "hi" and (x > b or (is_open and x == b)):
                return False
    return True


def holds_relation(key, clause, env, x):
    """Whether x keeps a relation of the row that names the key (True for any other condition)."""
    m = RELATION.match(clause)
    if bounds_of(clause) or not m or not re.search(rf"(?<!\w){re.escape(key.leaf)}(?!\w)", clause):
        return True
    try:
        lhs, rhs = (evaluate(m.group(i), {**env, key.leaf: x}) for i in (1, 3))
    except (NameError, SyntaxError, TypeError):
        return True  # words, not a relation of the scene's values
    return {"<": lhs < rhs, "<=": lhs <= rhs, ">": lhs > rhs, ">=": lhs >= rhs}[m.group(2)]


def relation_cases(key, clause, clauses, env, value):
    """A value just beyond the relation's boundary (and one just inside), found by bisection."""
    m = RELATION.match(clause)
    lhs, op, rhs = m.group(1), m.group(2), m.group(3)
    holds = lambda x: {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
                       ">=": lambda a, b: a >= b}[op](evaluate(lhs, {**env, key.leaf: x}), evaluate(rhs, {**env, key.leaf: x}))
    whole = key.type == "whole number"
    cands = {value}
    for k in range(-20, 40):
        for c in (value * 2.0 ** k, value + 2.0 ** k, value - 2.0 ** k, -(2.0 ** k), 2.0 ** k):
            cands.add(int(round(c)) if whole else c)
    cands = sorted(c for c in cands if primary_ok(key, clauses, env, c))
    good = [c for c in cands if holds(c)]
    bad = [c for c in cands if not holds(c)]
    if not good or not bad:
        return None
    g = value if holds(value) else good[0]
    b = min(bad, key=lambda c: abs(c - g))
    for _ in range(200):  # bisection to the boundary
        if whole and abs(b - g) <= 1:
            break
        mid = (g + b) // 2 if whole else 0.5 * (g + b)
        if mid in (g, b):
            break
        (g, b) = (mid, b) if holds(mid) else (g, mid)
    if whole:
        return b, g
    # a billionth past the boundary either side (not an ulp: the program may sum in another order)
    d = math.copysign(max(abs(b), 1.0) * 1e-9, b - g)
    out, inside = b + d, g - d
    if holds(out) or not primary_ok(key, clauses, env, out):
        out = b
    if not holds(inside) or not primary_ok(key, clauses, env, inside):
        inside = g
    return out, inside


# ---- the conditions in words: what each one is, checked by name ----------------------------------

def loose_height(echo):
    """The loose fill's height (docs/scenes.md, wall_height): N pi/2 E[s^2] s_max / (2 half_width fill_phi)."""
    g, p = echo["geometry"], echo["particles"]
    s = p["sizes"]
    ms, smax = 1.0, 1.0
    if s["distribution"] == "uniform" and s["spread"] > 0:
        ms, smax = 1 + s["spread"] ** 2 / 3, 1 + s["spread"]
    elif s["distribution"] == "gaussian" and s["spread"] > 0:
        c = s["cutoff"]
        phi = math.exp(-0.5 * c * c) / math.sqrt(2 * math.pi)
        ms, smax = 1 + s["spread"] ** 2 * (1 - 2 * c * phi / math.erf(c / math.sqrt(2))), 1 + c * s["spread"]
    return p["N"] * (math.pi / 2) * ms * smax / (2 * g["half_width"] * p["fill_phi"])


def fill_bottom(echo):
    g = echo["geometry"]
    if g["silo"] != "hopper":
        return 0.0
    return (g["half_width"] - 0.5 * g["W"]) / math.tan(math.radians(g["half_angle"]))


def case(edits, value, fragments=(), by_path=False, silo=None, sizes=None, key_path=None):
    return {"edits": edits, "value": value, "fragments": fragments, "by_path": by_path, "silo": silo, "sizes": sizes,
            "key_path": key_path}


def prose_cases(key, clause, echo):
    """The cases of a condition in words (None: not known to this script)."""
    k = key.path
    if clause == "resolves the shortest contact":
        return [case({tuple(k): 0.01}, 0.01, ["resolves the shortest contact"])]
    if clause == "2 half_width > the largest circle diameter":
        # discs of the mixture are sqrt 2 across: a silo 1.4 wide cannot hold one
        return [case({tuple(k): 0.7}, 0.7, ["the largest circle"])]
    if clause == "the loose fill at least one body high":
        return [case({tuple(k): 1e6}, 1e6, ["the loose fill of 600 bodies across the silo is"])]
    if clause == "the opening wider than the largest circle diameter":
        return [case({tuple(k): 1.4}, 1.4, ["largest circle diameter (1.4142135623730951"]),
                # base_orifices with L = 0: one opening of 2W
                case({tuple(k): 0.7, ("geometry", "L"): 0}, 0.7, ["largest circle diameter"], silo="base_orifices"),
                case({tuple(k): 0.75, ("geometry", "L"): 0}, 0.75, None, silo="base_orifices")]
    if clause == "above the loose fill's top":
        v = math.floor(fill_bottom(echo) + loose_height(echo)) - 1
        return [case({tuple(k): v}, v, ["above the walls"])]
    if clause == "the loose fill below a given wall_height":
        return [case({tuple(k): 3000, ("geometry", "wall_height"): 40}, 3000, ["the loose fill", "above the walls"])]
    if clause == "enough bodies to fill the cone":
        # the fewest bodies whose area N pi/2 over pi / (2 sqrt 3) exceeds the cone's (W/2 + half_width) x height;
        # W = 4.3 puts the edge 0.38 of a body from a whole N (at W = 4 it is one: a tie, left to round-off)
        echo = copy.deepcopy(echo)
        echo["geometry"]["W"] = 4.3
        g = echo["geometry"]
        cone = (g["W"] / 2 + g["half_width"]) * fill_bottom(echo)
        n = math.floor(cone * (math.pi / (2 * math.sqrt(3))) / (math.pi / 2)) + 1
        return [case({tuple(k): n - 1, ("geometry", "W"): 4.3}, n - 1, ["too few bodies to fill the hopper's cone"]),
                case({tuple(k): n, ("geometry", "W"): 4.3}, n, None)]
    if clause == "`2d` when X_db = 0":
        return [case({("particles", "X_db"): 0, tuple(k): "lammps_spheres"}, "lammps_spheres",
                     ["the scene has no dumbbells"]),
                case({("particles", "X_db"): 0, tuple(k): "2d"}, "2d", None)]
    if clause == "not mono: discs only":
        return [case({("particles", "X_db"): 0.5, ("particles", "sizes"): {"distribution": "uniform", "spread": 0.1}},
                     "uniform", ["polydisperse fills are of discs only"])]
    if clause == "not mono: a random fill":
        return [case({("particles", "fill"): "lattice", ("particles", "sizes"): {"distribution": "uniform", "spread": 0.1}},
                     "uniform", ['polydisperse fills need particles.fill = "random"'])]
    if clause == "0 for mono":
        return [case({("particles", "sizes"): {"distribution": "mono", "spread": 0.1}}, 0.1,
                     ['particles.sizes.distribution is "mono"'], sizes="mono")]
    if clause == "2 unless gaussian":
        return [case({("particles", "sizes"): {"distribution": "uniform", "spread": 0.1, "cutoff": 3}}, 3,
                     ['only a "gaussian" distribution has a cutoff'], sizes="uniform")]
    if clause == 'a folder this process can write in, or `""` (none)':
        return [case({tuple(k): "/proc/grainflow_keys_table"}, "/proc/grainflow_keys_table",
                     ["is not a folder this process can write in"]),
                case({tuple(k): ""}, "", None)]
    if clause == "the reinsertion band below the wall top":
        return [case({tuple(k): 1e6}, 1e6, ["the reinsertion band", "reaches above the walls"])]
    if clause == "false for a hopper":
        return [case({tuple(k): True}, True, ["the study defines no regions for a hopper"], silo="hopper")]
    if clause == "W > 15 and half_width > 22.5":
        return [case({tuple(k): True, ("geometry", "W"): 15}, True, ["needs an orifice width W > 15, got W = 15"]),
                case({tuple(k): True, ("geometry", "half_width"): 22.5}, True,
                     ["needs a silo half_width > 22.5, got 22.5"])]
    if clause == "lateral only":
        return [case({tuple(k): True}, True, ["are of the lateral silo"], silo="base_orifices")]
    if clause == "at most 10000 rectangles":
        return [case({tuple(k): [{}] * 10001}, None, ["an array of 10001 rectangles: at most 10000"], by_path=True)]
    if clause == "at least one region in all":
        return [case({tuple(k): [], tuple(k[:-1]) + ("study_regions",): False}, [], ["no regions"], by_path=True)]
    if clause == "each meeting the silo's interior":
        far = {"name": "far", "x0": 1000, "x1": 1001, "y0": 0, "y1": 1}
        return [case({tuple(k): [far]}, None, ["region 'far'", "lies outside the silo"], by_path=True,
                     key_path=k + [0])]
    if clause == "at least one sample from `from` to the end":
        return [case({tuple(k): 100}, 100, ["no sample between from"])]
    if clause == "at least one frame from `from` to the end":
        return [case({tuple(k): 100}, 100, ["no frame between from"])]
    if clause == "X_db > 0":
        return [case({("particles", "X_db"): 0}, None, ["the order parameter is of dumbbells"], by_path=True)]
    if clause == "the grid meets the silo's interior":
        axis = key.leaf[0]
        return [case({tuple(k[:-1]) + (axis + "0",): 1000, tuple(k[:-1]) + (axis + "1",): 1001}, None,
                     ["the grid", "lies outside the silo"], by_path=True, key_path=k[:-1])]
    if clause == "the grid fits in memory":
        # 1e-4 d: about 1e11 points, beyond any machine's memory
        return [case({tuple(k): 1e-4}, 1e-4, ["the run would need an estimated"])]
    if clause == "not empty":
        return [case({tuple(k): ""}, "", ["a region needs a name"])]
    if clause == "unique in the observer":
        r = copy.deepcopy(get(scene(), k[:-2])[0])
        return [case({tuple(k[:-2]): [r, r]}, r["name"], ["the name of", "regions[0]"], key_path=k[:-2] + [1, k[-1]])]
    return None


# ---- the defaults --------------------------------------------------------------------------------

def literal(text):
    """A default's JSON value: 1e-4, `"lateral"`, true, `[]`; a trailing (comment) dropped."""
    t = re.sub(r"\s+\([^()]*\)$", "", text).strip().strip("`")
    if t in ("true", "false"):
        return t == "true"
    if t == "[]":
        return []
    if re.fullmatch(r'"[^"]*"', t):
        return t[1:-1]
    if re.fullmatch(NUMBER, t):
        v = float(t)
        return int(v) if v == int(v) and "." not in t and "e" not in t.lower() else v
    raise ValueError(text)


def per_silo(text):
    items = re.findall(r"(\S+) \((lateral|base_orifices|hopper)\)", text)
    if items and ", ".join(f"{v} ({s})" for v, s in items) == text:
        return {s: literal(v) for v, s in items}
    return None


def same(a, b):
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
        return a == b
    return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))  # (a sum in another order than fill.hpp's)


def check_default(key):
    d = key.default
    silo, sizes = context_of(key)
    if key.leaf == "study_regions":
        # scene.json writes the study's regions out as rectangles (and study_regions false): a default
        # true is the study's regions before the user's, false the user's alone
        for s, want in per_silo(d).items():
            sc = scene(s)
            remove(sc, key.path)
            e = echo_of(sc)
            if e is None:
                continue
            user = get(scene(s), key.path[:-1])["regions"]
            got = get(e, key.path[:-1])["regions"]
            n_study = len(got) - len(user)
            check(get(e, key.path) is False and (n_study > 0) == want and
                  [r["name"] for r in got[n_study:]] == [r["name"] for r in user],
                  f"{key.s}: default {want} ({s}) should give the study's regions {'and' if want else 'not'} the user's; "
                  f"got {[r['name'] for r in got]}")
        return
    if key.leaf == "regions" and d == "`[]`":
        # absent is an empty list: the study's regions alone, as with "regions": []
        sc = scene(silo, sizes)
        remove(sc, key.path[:-1] + ["study_regions"])
        remove(sc, key.path)
        given = copy.deepcopy(sc)
        put(given, key.path, [])
        a, b = echo_of(sc), echo_of(given)
        if a is not None and b is not None:
            check(get(a, key.path) == get(b, key.path) and len(get(a, key.path)) > 0,
                  f"{key.s}: absent should be [] (the study's regions alone); got {get(a, key.path)}")
        return
    if d == "none: required":
        sc = scene(silo, sizes)
        remove(sc, key.path)
        refused(key, sc, None, "absent", ["a rectangle needs x0, x1, y0 and y1"], by_path=True)
        return
    if d == "absent (off)":
        sc = scene(silo, sizes)
        remove(sc, key.path)
        e = echo_of(sc)
        if e is not None:
            check(not has(e, key.path), f"{key.s}: absent should stay absent (off); validate filled it in")
        return
    if d == "the study's grid in the study's silos; otherwise across the silo":
        cases = [("lateral", {"half_width": 50, "W": 25, "side": "right"}, {"x0": -38.5, "x1": 48.5, "y0": 1.5, "y1": 148.5}),
                 ("base_orifices", {"half_width": 75, "W": 20, "L": 10}, {"x0": -68.5, "x1": 68.5, "y0": 1.5, "y1": 148.5}),
                 ("lateral", {"half_width": 50, "W": 25, "side": "left"}, None),
                 ("lateral", {}, None), ("hopper", {}, None)]
        for s, geo, study in cases:
            sc = scene(s)
            sc["geometry"].update(geo)
            for c in ("x0", "x1", "y0", "y1"):
                remove(sc, key.path[:-1] + [c])
            e = echo_of(sc)
            if e is None:
                continue
            if study is None:
                hw = e["geometry"]["half_width"]
                y1 = max(2.5, min(148.5, math.floor(0.4 * loose_height(e)) + 0.5))
                study = {"x0": -hw + 1.5, "x1": hw - 1.5, "y0": 1.5, "y1": y1}
            got = get(e, key.path[:-1])[key.leaf]
            check(same(got, study[key.leaf]), f"{key.s}: default in {s} {geo} should be {study[key.leaf]}, got {got}")
        return
    silos = per_silo(d) or {silo: d}
    for s, text in silos.items():
        sc = scene(s, sizes)
        remove(sc, key.path)
        e = echo_of(sc)
        if e is None:
            continue
        got = get(e, key.path) if has(e, key.path) else "(absent)"
        if not isinstance(text, str):
            want = text
        elif text == '`"auto"`: the loose fill\'s top + 10':
            want = fill_bottom(e) + loose_height(e) + 10  # the echo holds the walls' height
        elif text.startswith('`"auto"`: '):
            want = "auto"
            if key.leaf == "fit_from":
                AUTO_FIT_FROM[0] = text[len('`"auto"`: '):]
        elif text == "the fit window's start":
            ff = e["phases"]["discharge"]["fit_from"]
            want = evaluate(AUTO_FIT_FROM[0], env_of(e, key)) if ff == "auto" else ff
        elif text.startswith('`"region<k>"`'):
            want = "region0"
        else:
            try:
                want = literal(text)
            except ValueError:
                check(False, f"docs/scenes.md: the default '{text}' of {key.s} is not understood by {__file__}")
                continue
        check(same(got, want), f"{key.s}: default should be {show(want)} ({s}), validate filled in {show(got)}")


# ---- one row -------------------------------------------------------------------------------------

def wrong_type(key):
    t = key.type
    if t in ("number", 'number or "auto"'):
        return [("x", 'expected a number, got a string "x"')]
    if t == "whole number":
        return [("x", 'expected a whole number, got a string "x"'), (1.5, "must be a whole number")]
    if t == "true/false":
        return [(1, "expected true or false, got a number 1")]
    if t in ("name", "string"):
        return [(1, "expected a string, got a number 1")]
    if t == "array":
        return [("x", 'expected an array of rectangles, got a string "x"')]
    if t == "object":
        return [(3, "expected an object, got a number 3")]
    return []


def check_key(key):
    silo, sizes = context_of(key)
    base = scene(silo, sizes)
    echo = echo_of(base)
    if echo is None:
        return
    for v, fragment in wrong_type(key):
        sc = copy.deepcopy(base)
        put(sc, key.path, v)
        refused(key, sc, v if isinstance(v, float) else None, "wrong type", [f"{key.s}: {fragment}"
                if not isinstance(v, float) else fragment], by_path=not isinstance(v, float))
    if key.range == "":
        return
    clauses = [split_clause(c.strip()) for c in key.range.split(";")]
    for prefix, clause, exception in clauses:
        c_silo, c_sizes = context_of(key, prefix)
        ctx = scene(c_silo, c_sizes)
        e = echo_of(ctx)
        if e is None:
            continue
        env = env_of(e, key)
        value = get(e, key.path) if has(e, key.path) else None
        if value == "auto":  # a number or "auto": the number "auto" stands for
            value = env.get(key.leaf)
        what = f"range '{clause}'" + (f" ({prefix})" if prefix else "")
        if CHOICES.match(clause):
            options = re.findall(r"`([^`]+)`", clause)
            bad = options[0] + "x"  # (a misspelling: the message suggests the nearest)
            sc = copy.deepcopy(ctx)
            put(sc, key.path, bad)
            refused(key, sc, bad, what, [f"must be one of {', '.join(options)}"])
            for o in options:
                sc = copy.deepcopy(ctx)
                put(sc, key.path, o)
                accepted(key, sc, o, what)
            continue
        bs = bounds_of(clause)
        if bs:
            for expr, side, is_open in bs:
                b = evaluate(expr, env)
                if isinstance(b, float) and math.isinf(b):
                    continue
                v = outside(key, b, side, is_open)
                sc = copy.deepcopy(ctx)
                put(sc, key.path, v)
                refused(key, sc, v, f"{what}, just outside {expr}")
                edge = int(b) if key.type == "whole number" else b
                # (a closed end that breaks a relation of the row in this scene is that relation's case)
                if not is_open and all(holds_relation(key, c, env, edge) for _, c, _ in clauses):
                    sc = copy.deepcopy(ctx)
                    put(sc, key.path, edge)
                    accepted(key, sc, edge, f"{what}: its closed end {expr}")
            if exception is not None:
                sc = copy.deepcopy(ctx)
                put(sc, key.path, exception)
                accepted(key, sc, exception, f"{what}: or {exception}")
            continue
        cases = prose_cases(key, clause, e)
        if cases is None and RELATION.match(clause) and re.search(rf"(?<!\w){re.escape(key.leaf)}(?!\w)", clause):
            if not check(isinstance(value, (int, float)), f"{key.s}: '{clause}' relates a number, the scene holds {show(value)}"):
                continue
            found = relation_cases(key, clause, clauses, env, value)
            if not check(found is not None, f"{key.s}: no value in its range breaks '{clause}'"):
                continue
            out, inside = found
            sc = copy.deepcopy(ctx)
            put(sc, key.path, out)
            refused(key, sc, out, f"{what}, just beyond")
            sc = copy.deepcopy(ctx)
            put(sc, key.path, inside)
            accepted(key, sc, inside, f"{what}, just inside")
            continue
        if cases is None and RELATION.match(clause):
            continue  # a relation of another key of the row (x1 > x0 for y0)
        if not check(cases is not None, f"docs/scenes.md: the range condition '{clause}' of {key.s} is not understood "
                                        f"by {__file__} (add it to prose_cases)"):
            continue
        for c in cases:
            sc = scene(c["silo"] or c_silo, c["sizes"] or c_sizes)
            for path, v in c["edits"].items():
                put(sc, list(path), copy.deepcopy(v))
            k = Key(c["key_path"], vars(key)) if c["key_path"] else key
            if c["fragments"] is None:
                accepted(k, sc, c["value"], what)
            else:
                refused(k, sc, c["value"], what, c["fragments"], by_path=c["by_path"])


def leaf_paths(j, prefix=()):
    """Every key of the printed scene, arrays of objects by their first element ('regions[]')."""
    out = set()
    for k, v in j.items():
        p = prefix + (k,)
        out.add(p)
        if isinstance(v, dict):
            out |= leaf_paths(v, p)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out |= leaf_paths(v[0], p + (0,))
    return out


def main():
    t0 = time.time()
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    keys = parse_tables(DOCS.read_text())
    check(len(keys) > 60, f"docs/scenes.md: {len(keys)} keys read from the tables")
    # fit_from's default first: its formula is "auto"'s value in the others' conditions
    keys.sort(key=lambda k: k.s != "phases.discharge.fit_from")
    for key in keys:
        check_default(key)
    for key in keys:
        check_key(key)
    # completeness: what validate fills in, in each silo and size distribution, against the rows
    documented = {tuple(k.path) for k in keys}
    printed = set()
    for s in SILOS:
        sc = scene(s)
        sc["observers"]["order_parameter"]["director"] = "flow"
        e = echo_of(sc)
        if e:
            printed |= leaf_paths(e)
    for d in ("uniform", "gaussian"):
        e = echo_of(scene("lateral", d))
        if e:
            printed |= leaf_paths(e)
    sections = {p for p in printed if any(q[:len(p)] == p and q != p for q in documented)}
    for p in sorted(printed - documented - sections, key=str):
        check(False, f"validate fills in {dotted(list(p))}, which no row of docs/scenes.md's tables documents")
    for p in sorted(documented - printed, key=str):
        check(False, f"docs/scenes.md documents {dotted(list(p))}, which validate does not fill in")
    # every printed value of the documented type
    types = {tuple(k.path): k.type for k in keys}
    e = echo_of(scene("lateral"))
    for p, t in types.items():
        if e is None or not has(e, list(p)):
            continue
        v = get(e, list(p))
        ok = {"number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
              "whole number": lambda v: isinstance(v, int) and not isinstance(v, bool),
              "true/false": lambda v: isinstance(v, bool), "name": lambda v: isinstance(v, str),
              "string": lambda v: isinstance(v, str), "array": lambda v: isinstance(v, list),
              "object": lambda v: isinstance(v, dict),
              'number or "auto"': lambda v: v == "auto" or (isinstance(v, (int, float)) and not isinstance(v, bool))}[t](v)
        check(ok, f"{dotted(list(p))}: validate filled in {show(v)}, not of the documented type {t}")
    print(f"keys_table: {len(keys)} keys, {counts['checks']} checks, {counts['validate']} validate and "
          f"{counts['run']} run commands; closed ends and values inside: {probe_hits}; "
          f"{time.time() - t0:.1f} s; {len(failures)} failures")
    sys.exit(1 if failures else 0)


main()
