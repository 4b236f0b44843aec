#!/usr/bin/env python3
"""Writes tests/bad/: hostile scripts and URDFs, each with its expected diagnostic in its
first line. The expectation's line:col is computed here, independently of Tactus, from the
marked text (`at`): lines end at LF, CRLF or a lone CR; columns count characters; a leading
byte-order mark takes no column. Run from the repository root; tests/it/hardening.rs replays."""
import os, re

OUT = "tests/bad"
H = '''task "bad"
robot rpy6 from "../../programs/robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }
start joints (0, 40, 85, 0, -35, 0) deg
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
s0 = pose in board (0, -0.3, -0.05) m
move linear to s0 speed 0.1 m/s
'''
W = '''wipe in board {
    force z 10 N
    path line to (0, 0.3, 0) m
    speed 0.2 m/s
}
'''

def line_col(text, off):
    line, start = 1, 0
    i = 0
    while i < off:
        c = text[i]
        if c == '\r' and i + 1 < len(text) and text[i + 1] == '\n':
            i += 2; line += 1; start = i; continue
        if c in '\r\n':
            line += 1; start = i + 1
        i += 1
    col = off - start + 1
    if start == 0 and text.startswith('\ufeff'):
        col -= 1
    return line, col

def script(name, body, code, at, msg, nth=1):
    header = f"// expect: {code} at LINE:COL: {msg}\n"
    bom = "\ufeff" if body.startswith("\ufeff") else ""
    body = body[len(bom):]
    header = bom + header
    text = header + body
    off = -1
    for _ in range(nth):
        off = text.index(at, off + 1 if off >= 0 else len(header))
    l, c = line_col(text, off)
    text = header.replace("LINE:COL", f"{l}:{c}") + body
    with open(os.path.join(OUT, name + ".tact"), "w", newline="", encoding="utf-8") as f:
        f.write(text)

def urdf(name, body, msg):
    with open(os.path.join(OUT, name + ".urdf"), "w", encoding="utf-8") as f:
        f.write(f"<!-- expect: E040: {msg} -->\n" + body)

ZW = '\u200b'
cases = [
  # invisible and confusable characters (E070)
  ("zero_width_space", H.replace("tool eraser", "tool" + ZW + "eraser"), "E070", ZW, "U+200B ZERO WIDTH SPACE"),
  ("no_break_space", H.replace("tool eraser", "tool\u00a0eraser"), "E070", "\u00a0", "U+00A0 NO-BREAK SPACE"),
  ("word_joiner", H + "move linear\u2060to s0\n", "E070", "\u2060", "U+2060 WORD JOINER"),
  ("cyrillic_o", H.replace("tool eraser", "t\u043eol eraser"), "E070", "\u043e", "U+043E CYRILLIC SMALL LETTER O, which looks like `o`"),
  ("cyrillic_a_in_name", H + "move linear to s\u0430 speed 0.1 m/s\n", "E070", "\u0430", "U+0430 CYRILLIC SMALL LETTER A"),
  ("greek_omicron", H.replace("frame board", "frame b\u03bfard"), "E070", "\u03bf", "U+03BF GREEK SMALL LETTER OMICRON"),
  ("minus_sign", H.replace("(0, -0.3, -0.05)", "(0, \u22120.3, -0.05)"), "E070", "\u2212", "U+2212 MINUS SIGN, which looks like `-`"),
  ("en_dash", H.replace("-35", "\u201335"), "E070", "\u2013", "U+2013 EN DASH"),
  ("curly_quotes", H.replace('task "bad"', 'task \u201cbad\u201d'), "E070", "\u201c", "U+201C LEFT DOUBLE QUOTATION MARK"),
  ("fullwidth_paren", H.replace("s0 = pose in board (0,", "s0 = pose in board \uff080,"), "E070", "\uff08", "U+FF08 FULLWIDTH LEFT PARENTHESIS"),
  ("rtl_override", H + "move linear to \u202es0 speed 0.1 m/s\n", "E070", "\u202e", "U+202E RIGHT-TO-LEFT OVERRIDE"),
  ("bom_in_the_middle", H + "\ufeffmove linear to s0\n", "E070", "\ufeff", "U+FEFF ZERO WIDTH NO-BREAK SPACE"),
  ("form_feed", H + "\x0cmove linear to s0\n", "E070", "\x0c", "U+000C FORM FEED"),
  ("nul_byte", H + "move linear to s0\x00\n", "E070", "\x00", "U+0000 NULL"),
  ("degree_sign", H.replace("rpy (0, 90, 0) deg", "rpy (0, 90, 0) \u00b0"), "E070", "\u00b0", "U+00B0 DEGREE SIGN, which looks like `deg`"),
  ("greek_mu_for_micro", H + "wait 5 \u03bcs\n", "E070", "\u03bc", "U+03BC GREEK SMALL LETTER MU"),
  ("ideographic_space", H + "wait\u30001 s\n", "E070", "\u3000", "U+3000 IDEOGRAPHIC SPACE"),
  ("emoji", H + "wait 1 s \U0001F916\n", "E070", "\U0001F916", "non-ASCII character U+1F916"),
  # locations: CR-only, CRLF, tabs, BOM
  ("cr_only_line_endings", (H + "move linear to nowhere speed 0.1 m/s\n").replace("\n", "\r"), "E022", "nowhere", "unknown pose `nowhere`"),
  ("cr_only_comment_ends_at_cr", ("// a comment\n" + H + "move linear to nowhere speed 0.1 m/s\n").replace("\n", "\r"), "E022", "nowhere", "unknown pose `nowhere`"),
  ("crlf_line_endings", (H + "move linear to nowhere speed 0.1 m/s\n").replace("\n", "\r\n"), "E022", "nowhere", "unknown pose `nowhere`"),
  ("mixed_line_endings", H.replace("\n", "\r", 3) + "move linear to nowhere speed 0.1 m/s\r\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("tabs_before_error", H + "\tmove\tlinear\tto\tnowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("leading_bom_accepted", "\ufeff" + H + "move linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  # comments wherever white space is, and the nesting guard agreeing with them
  ("comment_in_vector_ok", H.replace("(0.80, 0, 0.45)", "(0.80, /* x */ 0, // y\n 0.45)") + "move linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("comment_before_unit_ok", H + "wait 1 /* one */ s\nmove linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("comment_between_words_ok", H + "move /* c */ linear /* c */ to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("braces_in_block_comment", "/* " + "{(" * 40 + " */\n" + H + "move linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("braces_in_line_comment", "// " + "{" * 40 + "\n" + H + "move linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("braces_in_string", H.replace('task "bad"', 'task "' + "{" * 40 + '"') + "move linear to nowhere\n", "E022", "nowhere", "unknown pose `nowhere`"),
  ("deep_repeat_nesting", H + "repeat 2 {\n" * 33 + "}\n" * 33, "E010", "{", "nesting deeper than 32 levels", 34),
  ("deep_parens", H + "wait " + "(" * 40 + "\n", "E010", "(", "nesting deeper than 32 levels", 39),
  ("unterminated_block_comment", H + "/* never closed\nmove linear to s0\n", "E012", "/*", "unterminated comment"),
  # sizes
  ("long_name", H + "move linear to " + "p" * 65 + "\n", "E071", "ppp", "a name of 65 characters; the limit is 64"),
  ("long_line", H + "// " + "x" * 10001 + "\n", "E072", "xxx\n", "a line of 10004 bytes; the limit is 10000"),
  # clauses given twice
  ("move_speed_twice", H + "move linear to s0 speed 0.1 m/s speed 5 m/s\n", "E035", "speed 5", "`speed` is given twice"),
  ("move_accel_twice", H + "move linear to s0 accel 1 m/s^2 accel 9 m/s^2\n", "E035", "accel 9", "`accel` is given twice"),
  ("retreat_speed_twice", H + "retreat 0.05 m along -z in board speed 0.1 m/s speed 1 m/s\n", "E035", "speed 1 ", "`speed` is given twice"),
  ("retreat_along_twice", H + "retreat 0.05 m along -z in board along +z in board\n", "E035", "along +z", "`along` is given twice"),
  ("wipe_limit_twice", H + W.replace("speed 0.2 m/s", "speed 0.2 m/s\n    limit force 20 N\n    limit force 90 N"), "E035", "limit force 90", "`limit` is given twice"),
  ("tool_mass_twice", H.replace("mass 0.15 kg;", "mass 0.15 kg; mass 9 kg;"), "E035", "mass 9", "`mass` is given twice"),
  # numbers that cannot be meant
  ("negative_armature", H.replace('rpy6.urdf"', 'rpy6.urdf" { armature (0.1, 0.1, -0.1, 0.1, 0.1, 0.1) kg*m^2 }'), "E032", "(0.1, 0.1, -0.1", "armature of joint 3 is negative"),
  ("negative_joint_damping", H.replace('rpy6.urdf"', 'rpy6.urdf" { damping (-1, 0, 0, 0, 0, 0) Nms/rad }'), "E032", "(-1, 0", "joint damping of joint 1 is negative"),
  ("absurd_armature", H.replace('rpy6.urdf"', 'rpy6.urdf" { armature (1000, 0.1, 0.1, 0.1, 0.1, 0.1) kg*m^2 }'), "E037", "(1000", "armature of"),
  ("absurd_tool_mass", H.replace("mass 0.15 kg", "mass 5000 kg"), "E037", "5000 kg", "a tool mass of 5000 kg is beyond what Tactus accepts"),
  ("absurd_tool_shape", H.replace("box (0.12, 0.05, 0.03) m", "box (120, 0.05, 0.03) m"), "E037", "shape box (120", "a tool size"),
  ("absurd_tcp", H.replace("tcp (0, 0, 0.045) m", "tcp (0, 0, 45) m"), "E037", "(0, 0, 45) m", "a TCP offset"),
  ("absurd_workpiece", H + "workpiece w box (90, 1.2, 0.02) m at board\n", "E037", "box (90", "a workpiece size"),
  ("absurd_deviation_tilt", H + "workpiece w box (0.9, 1.2, 0.02) m at board deviation tilt 80 deg about x\n", "E037", "tilt 80", "a deviation tilt"),
  ("absurd_deviation_offset", H + "workpiece w box (0.9, 1.2, 0.02) m at board deviation offset 5 m along z\n", "E037", "offset 5", "a deviation offset"),
  ("absurd_deviation_summed", H + "workpiece w box (0.9, 1.2, 0.02) m at board deviation tilt 30 deg about x, tilt 30 deg about x\n", "E037", "tilt 30", "a deviation tilt", 2),
  ("absurd_retreat", H + "retreat 500 m along -z in board\n", "E037", "500 m", "a retreat distance of 500 m"),
  ("absurd_linear_speed", H + "move linear to s0 speed 1000 m/s\n", "E037", "1000 m/s", "a speed of 1000 m/s"),
  ("joint_speed_beyond_urdf", H + "move to joints (0, 40, 85, 0, -35, 0) deg speed 1000 deg/s\n", "E037", "1000 deg/s", "a speed of 1000 deg/s"),
  ("absurd_wipe_speed", H + W.replace("speed 0.2 m/s", "speed 20 m/s"), "E037", "20 m/s", "a speed of 20 m/s"),
  ("absurd_approach_speed", H + "contact in board {\n    approach +z speed 50 m/s\n    until force z >= 5 N\n}\n", "E037", "50 m/s", "an approach speed"),
  ("absurd_accel", H + "move linear to s0 accel 1000 m/s^2\n", "E037", "1000 m/s^2", "an acceleration"),
  ("nan_in_vector", H + "p1 = pose in board (nan, 0, 0) m\n", "E008", "nan", "`nan` is not a usable number"),
  ("inf_wait", H + "wait inf s\n", "E008", "inf", "`inf` is not a usable number"),
  # structure
  ("repeated_edge_point", H + "follow edge in board {\n    force z 5 N\n    edge through (0, 0, 0) m, (0, 0.1, 0) m, (0, 0.1, 0) m\n    speed 0.05 m/s\n}\n", "E033", "(0, 0.1, 0) m\n", "the edge repeats a point", 1),
  ("motion_before_robot", H.replace("move linear to s0 speed 0.1 m/s\n", "").replace('task "bad"\n', 'task "bad"\nmove to joints (0, 40, 85, 0, -35, 0) deg\n'), "E024", "move", "motion command before the `robot` is declared"),
  ("motion_before_tool", H.replace("move linear to s0 speed 0.1 m/s\n", "").replace("tool eraser", "move to joints (0, 40, 85, 0, -35, 0) deg\ntool eraser"), "E024", "move to joints", "motion command before the `tool` is declared"),
  ("repeat_product_overflows", H + "repeat 1000000 { repeat 1000000 { repeat 1000000 { repeat 1000000 { zero sensor } } } }\n", "E037", "1000000", "makes the plan too long", 4),
  ("zero_time_steps_repeated", H + "repeat 1000000 { repeat 1000000 { wait 0 s } }\n", "E037", "1000000", "makes the plan too long", 2),
  ("raster_too_many_waypoints", H + W.replace("path line to (0, 0.3, 0) m", "path raster size (0.3, 0.3) m pitch 1e-9 m"), "E033", "path raster", "more than 100000 waypoints"),
  ("spiral_too_many_waypoints", H + W.replace("path line to (0, 0.3, 0) m", "path spiral radius 1e12 m pitch 1e-12 m"), "E033", "path spiral", "more than 100000 waypoints"),
  ("count_out_of_range", H + "repeat 99999999999999999999 { wait 1 s }\n", "E008", "99999999999999999999", "is out of range"),
  # work bounded by design (issue 19.3): durations that would run for centuries
  ("wait_for_centuries", H + "wait 1e11 s\n", "E090", "wait 1e11 s", "s, 3169 years (waiting)"),
  ("hold_for_centuries", H + "hold in board { force z 10 N; for 1e11 s }\n", "E090", "hold in board", "this step would take"),
  ("within_for_centuries", H + "contact in board {\n    approach +z speed 0.02 m/s\n    until force z >= 8 N within 1e12 s\n}\n", "E090", "contact in board", "waiting up to its `within`"),
  ("crawling_speed", H + "s1 = pose in board (0, 0.3, -0.05) m\nmove linear to s1 speed 1e-12 m/s\n", "E090", "move linear to s1", "years (at its speed)"),
  ("crawling_wipe", H + W.replace("speed 0.2 m/s", "speed 1e-12 m/s"), "E090", "wipe in board", "its path at its speed"),
  ("task_for_days", H + "repeat 30 { wait 3000 s }\n", "E091", "wait 3000 s", "with this step the task would take"),
  ("robot_from_bad_urdf", H.replace("../../programs/robots/rpy6.urdf", "revolute_without_limit.urdf"), "E040", '"revolute_without_limit.urdf"', "has no `<limit>`"),
  ("robot_from_a_directory", H.replace("../../programs/robots/rpy6.urdf", "."), "E040", '"."', "it is a directory"),
]

RPY6 = open("programs/robots/rpy6.urdf", encoding="utf-8").read()
def j(name):  # the text of joint `name` in rpy6
    m = re.search(r'<joint name="%s".*?</joint>' % name, RPY6, re.S)
    return m.group(0)
J1 = j("joint1")
urdfs = [
  ("duplicate_joint_name", RPY6.replace('<joint name="joint2"', '<joint name="joint1"'), "two joints are named `joint1`"),
  ("duplicate_link_name", RPY6.replace('</robot>', '<link name="link1"/>\n</robot>'), "two links are named `link1`"),
  ("revolute_without_limit", RPY6.replace(re.search(r"<limit[^>]*/>", J1).group(0), ""), "joint `joint1` is revolute but has no `<limit>`"),
  ("negative_effort", RPY6.replace('effort="150"', 'effort="-150"', 1), "negative effort limit"),
  ("negative_velocity", RPY6.replace('velocity="2.5"', 'velocity="-2.5"', 1), "negative velocity limit"),
  ("zero_velocity", RPY6.replace('velocity="2.5"', 'velocity="0"', 1), "zero velocity limit"),
  ("nan_origin", RPY6.replace(re.search(r'<origin xyz="[^"]*"', J1).group(0), '<origin xyz="0 NaN 0"', 1), "origin xyz of `joint1` is not a finite number"),
  ("inf_origin", RPY6.replace(re.search(r'<origin xyz="[^"]*"', J1).group(0), '<origin xyz="0 0 inf"', 1), "not a finite number"),
  ("absurd_origin", RPY6.replace(re.search(r'<origin xyz="[^"]*"', J1).group(0), '<origin xyz="0 0 1e9"', 1), "from its parent link; the limit is 100 m"),
  ("deep_xml", RPY6.replace('</robot>', "<a>" * 70 + "</a>" * 70 + "\n</robot>"), "nest deeper than 64 levels"),
  ("doctype_entities", '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>\n' + RPY6.split("?>", 1)[-1], "DOCTYPE"),
  ("not_xml", "this is not a robot description\n", "cannot read the URDF"),
  ("lower_above_upper", RPY6.replace('lower="-2.967060" upper="2.967060"', 'lower="2.967060" upper="-2.967060"', 1), "lower limit 2.96706 above upper limit -2.96706"),
  ("missing_parent_link", RPY6.replace('<parent link="base_link"/>', '<parent link="nowhere"/>', 1), "names parent link `nowhere`"),
  ("negative_mass", RPY6.replace(re.search(r'<mass value="[^"]*"', RPY6).group(0), '<mass value="-1"', 1), "negative mass"),
]

os.makedirs(OUT, exist_ok=True)
for f in os.listdir(OUT):
    if f.endswith((".tact", ".urdf")):
        os.remove(os.path.join(OUT, f))
for c in cases:
    script(*c)
for u in urdfs:
    urdf(*u)
print(len(cases), "scripts,", len(urdfs), "URDFs")
