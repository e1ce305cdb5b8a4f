"""The product image's A2L (egrctl a2l): every field of egrfw_ctrl_cfg_t and egrfw_telemetry_t,
checked against the image's DWARF (read here with pyelftools, independent of a2ltool) and by
`a2ltool --check`; and the telemetry's MF4 channels, derived from the same header."""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from cli_runner import egrctl
from egrctl._native import ffi
from egrctl.a2l import CAL_SYMBOL, a2ltool, addresses, calibration_leaves, generate, telemetry_leaves
from egrctl.a2l_fields import leaves, parse_doc
from egrctl.errors import EgrctlError
from egrctl.tuning import field_docs

# DWARF base type -> A2L data type (arm-none-eabi-gcc's names)
DWARF_A2L = {
    "float": "FLOAT32_IEEE",
    "unsigned char": "UBYTE",
    "short unsigned int": "UWORD",
    "short int": "SWORD",  # the debounce thresholds
    "signed char": "SBYTE",
    "long unsigned int": "ULONG",
    "unsigned int": "ULONG",
    "long int": "SLONG",
    "int": "SLONG",
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("needs arm-none-eabi-gcc (the product image is built)")
    d = tmp_path_factory.mktemp("a2l")
    r = egrctl("a2l", "--out", str(d / "egrfw.a2l"), "--build-dir", str(d / "build"))
    assert r.returncode == 0, r.stderr
    assert "No problems found" in r.stdout
    return d / "egrfw.a2l", d / "build" / "egrfw_target.elf"


def _dwarf_leaves(elf: Path, var: str, member: str = "") -> tuple[int, dict[str, tuple[int, int, str]]]:
    """(symbol address, {dotted member: (offset in var, size, base type)}) of a global of the
    image, from its DWARF and symbol table; member: only the members under it (tlm)."""
    from elftools.elf.elffile import ELFFile

    with elf.open("rb") as f:
        e = ELFFile(f)
        sym = next(s for s in e.get_section_by_name(".symtab").iter_symbols() if s.name == var)
        die = None
        for cu in e.get_dwarf_info().iter_CUs():
            for d in cu.get_top_DIE().iter_children():
                if (
                    d.tag == "DW_TAG_variable"
                    and d.attributes.get("DW_AT_name")
                    and d.attributes["DW_AT_name"].value == var.encode()
                ):
                    die = d
        assert die is not None, var

        def strip(t):
            while t.tag in ("DW_TAG_typedef", "DW_TAG_const_type", "DW_TAG_volatile_type"):
                t = t.get_DIE_from_attribute("DW_AT_type")
            return t

        out: dict[str, tuple[int, int, str]] = {}

        def walk(t, prefix: str, base: int) -> None:
            t = strip(t)
            for m in t.iter_children():
                name = m.attributes["DW_AT_name"].value.decode()
                at = base + m.attributes["DW_AT_data_member_location"].value
                mt = strip(m.get_DIE_from_attribute("DW_AT_type"))
                if mt.tag == "DW_TAG_structure_type":
                    walk(mt, f"{prefix}{name}.", at)
                elif mt.tag == "DW_TAG_array_type":
                    item = strip(mt.get_DIE_from_attribute("DW_AT_type"))
                    if item.tag == "DW_TAG_structure_type":  # element by element, name[k].field
                        count = next(mt.iter_children()).attributes["DW_AT_upper_bound"].value + 1
                        for k in range(count):
                            walk(item, f"{prefix}{name}[{k}].", at + k * item.attributes["DW_AT_byte_size"].value)
                        continue
                    out[prefix + name] = (
                        at,
                        item.attributes["DW_AT_byte_size"].value,
                        item.attributes["DW_AT_name"].value.decode(),
                    )
                elif mt.tag == "DW_TAG_base_type":
                    out[prefix + name] = (
                        at,
                        mt.attributes["DW_AT_byte_size"].value,
                        mt.attributes["DW_AT_name"].value.decode(),
                    )
                # pointers (ctrl's cfg) are not part of the A2L

        walk(die.get_DIE_from_attribute("DW_AT_type"), "", 0)
        if member:
            out = {k[len(member) + 1 :]: v for k, v in out.items() if k.startswith(member + ".")}
        return int(sym["st_value"]), out


def _compare_calibration(a2l: dict, elf: Path) -> list[str]:
    """Every config field of the image's DWARF in the A2L at its address, size and type."""
    wrong = []
    cal_base, cal = _dwarf_leaves(elf, CAL_SYMBOL)
    names = {lf.path.removeprefix("cfg."): lf.path for lf in calibration_leaves()}
    for dotted, (off, size, base) in cal.items():
        if dotted.endswith((".n", ".x", ".y")):  # a table: n and x are the AXIS_PTS, y the CURVE
            table, part = dotted.rsplit(".", 1)
            item = {"n": f"{table}.x", "x": None, "y": table}[part]
            if item is None:
                continue
            want_block, name = ("AXIS_PTS", item) if part == "n" else ("CHARACTERISTIC", item)
        else:
            part, want_block, name = "", "CHARACTERISTIC", names.get(dotted, dotted)
        got = a2l.get(name)
        if got is None:
            wrong.append(f"{dotted}: missing")
            continue
        block, addr, layout = got
        if block != want_block or addr != cal_base + off:
            wrong.append(f"{dotted}: {block} at 0x{addr:X}, the ELF has 0x{cal_base + off:X}")
        want = "RL_AXIS_N_UBYTE_FLOAT32_IEEE" if part == "n" else f"RL_VALUE_{DWARF_A2L[base]}"
        if part == "n" and base != "unsigned char":
            wrong.append(f"{dotted}: the ELF's count is {base}, the axis layout has UBYTE")
        if layout != want:
            wrong.append(f"{dotted}: {layout} but the ELF's type is {base} ({size} B)")
    return wrong


def _compare_telemetry(a2l: dict, elf: Path) -> list[str]:
    """Every telemetry field of the image's DWARF in the A2L at its address and type."""
    wrong = []
    tlm_base, tlm = _dwarf_leaves(elf, "ctrl", "tlm")
    for name, (off, size, base) in tlm.items():  # off: in ctrl (target layout, with its pointers)
        got = a2l.get(name)
        if got is None:
            wrong.append(f"tlm.{name}: missing")
        elif got != ("MEASUREMENT", tlm_base + off, DWARF_A2L[base]):
            wrong.append(f"tlm.{name}: {got}, the ELF has 0x{tlm_base + off:X} {base} ({size} B)")
    return wrong


def _compare(text: str, elf: Path) -> list[str]:
    """Every config and telemetry field of the image's DWARF in the A2L at its address, size and type."""
    a2l = addresses(text)
    return _compare_calibration(a2l, elf) + _compare_telemetry(a2l, elf)


def test_every_field_at_the_elfs_address_size_and_type(built):
    a2l, elf = built
    text = a2l.read_text()
    assert _compare(text, elf) == []
    # and the comparison fails when one is wrong or missing (the checks check)
    a = addresses(text)
    addr = a["precision.breakaway.open_A"][1]
    broken = text.replace(f"VALUE 0x{addr:X} RL_VALUE_FLOAT32_IEEE", f"VALUE 0x{addr + 4:X} RL_VALUE_FLOAT32_IEEE", 1)
    assert _compare(broken, elf) == [
        f"precision.breakaway.open_A: CHARACTERISTIC at 0x{addr + 4:X}, the ELF has 0x{addr:X}"
    ]
    assert _compare(text.replace("MEASUREMENT prec_lag_s ", "MEASUREMENT prec_lag_x ", 1), elf) == [
        "tlm.prec_lag_s: missing"
    ]
    assert _compare(text.replace("RL_VALUE_UWORD 0 CM_I_counts", "RL_VALUE_UBYTE 0 CM_I_counts", 1), elf) == [
        "adc_at_0pct: RL_VALUE_UBYTE but the ELF's type is short unsigned int (2 B)"
    ]


def test_a2ltool_check_passes(built):
    a2l, _ = built
    r = subprocess.run([a2ltool(), str(a2l), "--check", "--strict"], capture_output=True, text=True)
    assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr


def test_the_a2l_holds_units_limits_texts_and_curves(built):
    text = built[0].read_text()
    block = text[text.index("/begin CHARACTERISTIC precision.breakaway.open_A") :]
    block = block[: block.index("/end CHARACTERISTIC")]
    assert 'PHYS_UNIT "A"' in block and " CM_F_A 0 3.40282" in block  # unit and ">= 0" from its comment
    assert "/begin CHARACTERISTIC current_loop.over_unwind" in text and "CM_F_one 0 1" in text  # [0, 1)
    assert "/begin CHARACTERISTIC proposed.ff_open " in text and "AXIS_PTS_REF proposed.ff_open.x" in text
    assert "/begin AXIS_PTS precision.kin.x" in text
    assert 'TAB_VERB 4 0 "move" 1 "settle" 2 "pulse" 3 "hold"' in text  # prec_phase
    assert "/begin CHARACTERISTIC cfg.mode " in text and "/begin MEASUREMENT mode " in text
    assert "/begin MEASUREMENT flags.safe_state " in text and "BIT_MASK 0x80" in text
    # a DTC bit by its code, its name (dtc_table.h) in the description
    assert (
        '/begin MEASUREMENT dtc_failed.P0409 "dtc_failed bit 0x4: P0409 EGR position sensor A stuck: no change' in text
    )


def test_units_come_from_every_comment():
    d = parse_doc("A: current limit (20), > 0")
    assert (d.unit, d.meaning, d.lower, d.upper, d.conventional) == ("A", "current limit (20), > 0", 0.0, None, True)
    d = parse_doc("fast ticks: widest pulse half (60), w_min_ticks..127")
    assert (d.lower, d.upper) == (None, 127.0)
    assert not parse_doc("position ADC below -> sensor fault").conventional  # no "unit:"
    d = parse_doc("1: filter coefficient per tick, [0, 1]; 0: observer off (0.15, ~0.3 ms)")
    assert (d.unit, d.lower, d.upper) == ("", 0.0, 1.0)
    d = parse_doc("fast ticks: narrowest pulse half (4), 1..30")
    assert (d.unit, d.lower, d.upper) == ("fast ticks", 1.0, 30.0)
    d = parse_doc("samples: the window of a fit (200), >= n_min")
    assert (d.unit, d.lower, d.upper) == ("samples", None, None)
    # every field of both structs says its unit (the header's "unit: meaning")
    missing = [lf.path for lf in leaves("egrfw_ctrl_cfg_t") + leaves("egrfw_telemetry_t") if not lf.doc.conventional]
    assert missing == [], "header comments without 'unit: meaning' (the A2L and MF4 units come from them)"


def test_every_telemetry_field_is_a_measurement_and_an_mf4_channel(tmp_path):
    """A field of egrfw_telemetry_t is a MEASUREMENT and an MF4 channel with its header's unit,
    comment and value-to-text, without any list to extend (so a DTC field will be too)."""
    from asammdf import MDF

    from egrctl.channels import CHANNELS
    from egrctl.sil import simulate
    from egrctl.sil_log import write_sil_log
    from egrctl.valve import load_valve

    fields = [n for n, _ in ffi.typeof("egrfw_telemetry_t").fields]
    assert [lf.path for lf in telemetry_leaves()] == fields
    run = simulate(load_valve(Path(__file__).resolve().parents[1] / "valves" / "default.toml"), "precision", 40.0, 0.05)
    mdf = MDF(str(write_sil_log(tmp_path / "r.mf4", run["arrays"], 12.0)))
    try:
        docs = field_docs()["egrfw_telemetry_t"]
        for leaf in telemetry_leaves():
            sig = mdf.get(leaf.path, raw=True)
            assert sig.unit == docs[leaf.path].partition(": ")[0], leaf.path  # the header's unit
            assert sig.comment == docs[leaf.path].partition(": ")[2], leaf.path  # and its meaning
            assert str(sig.samples.dtype) == CHANNELS[leaf.path].dtype, leaf.path
        for name, text in (("mode", "precision"), ("flags", "safe_state"), ("prec_phase", "hold"), ("in_band", "in")):
            conv = mdf.get(name, raw=True).conversion
            assert conv is not None and text in str(conv.metadata()) + str(conv), name
        assert set(mdf.get("mode").samples) == {b"precision"}
        assert set(mdf.get("prec_phase").samples) <= {b"move", b"settle", b"pulse", b"hold"}
    finally:
        mdf.close()


def test_an_elf_that_is_not_the_image_is_refused(tmp_path):
    from egrctl.a2l import symbols

    bogus = tmp_path / "x.elf"
    bogus.write_bytes(b"not an elf")
    with pytest.raises(EgrctlError, match="not a readable ELF"):
        symbols(bogus, ("egrfw_calibration",))


def test_the_configs_egrctl_runs_lie_within_the_a2l_limits():
    """The limits read from the header comments hold for the defaults and for the configs of
    every controller on every shipped valve (a misread limit would refuse a good calibration)."""
    from egrctl.tuning import CONTROLLERS, _value_of, firmware_config
    from egrctl.valve import load_valve

    cfgs = [ffi.new("egrfw_ctrl_cfg_t *")]
    from egrctl._native import lib

    lib.egrfw_ctrl_cfg_default(cfgs[0])
    for v in sorted((Path(__file__).resolve().parents[1] / "valves").glob("*.toml")):
        if v.name == "tolerances.toml":
            continue
        # the product image, which the A2L describes, has no etb_pid (the peer runs on the host only)
        cfgs += [firmware_config(load_valve(v), c) for c in CONTROLLERS if c != "etb_pid"]
    outside = set()
    for cfg in cfgs:
        for leaf in calibration_leaves():
            if leaf.kind != "VALUE":
                continue
            lo, hi = leaf.limits()
            x = _value_of(cfg, leaf.path.removeprefix("cfg."))
            if not lo <= x <= hi:
                outside.add(f"{leaf.path} = {x:g} outside [{lo:g}, {hi:g}]")
    assert sorted(outside) == []


def test_a_new_telemetry_field_or_array_is_in_the_a2l(monkeypatch, tmp_path):
    """What the generator does with a field it has not seen: a DTC status byte (ISO 14229 bit
    texts, as in the MF4) and an array (a MEASUREMENT with MATRIX_DIM; VAL_BLK in the config)."""
    import egrctl.a2l as a2l
    from egrctl.a2l_fields import Doc, Leaf

    real = a2l.leaves

    def more(name):
        out = real(name)
        if name == "egrfw_telemetry_t":
            out.append(
                Leaf("dtc_pos_sensor", "VALUE", 76, "uint8_t", Doc("", "position sensor DTC status", None, None))
            )
            out.append(Leaf("dtc_counts", "VAL_BLK", 80, "uint16_t", Doc("", "occurrences", None, None), points_max=4))
        else:
            out.append(
                Leaf("supervisor.thresholds", "VAL_BLK", 9999, "float", Doc("A", "thresholds", 0.0, None), points_max=3)
            )
        return out

    monkeypatch.setattr(a2l, "leaves", more)
    text = a2l.render()
    assert "/begin MEASUREMENT dtc_pos_sensor " in text and "/begin MEASUREMENT dtc_pos_sensor.confirmedDTC " in text
    assert "/begin MEASUREMENT dtc_counts " in text and "MATRIX_DIM 4" in text
    assert '/begin CHARACTERISTIC supervisor.thresholds "thresholds" VAL_BLK' in text and "MATRIX_DIM 3" in text
    (tmp_path / "new.a2l").write_text(text)
    r = subprocess.run([a2ltool(), str(tmp_path / "new.a2l"), "--check", "--strict"], capture_output=True, text=True)
    assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr


def test_texts_with_colons_quotes_and_line_breaks_are_a2l_strings(monkeypatch, tmp_path):
    """A DTC name (dtc_table.h: "... stuck: no change while ...") is a bit text: the bit's
    MEASUREMENT is named by its code and the name is in the quoted description; a double
    quote, a backslash or a line break in any text is escaped or flattened, so that a2ltool
    tokenizes the file and reads the texts back as they were."""
    import egrctl.a2l as a2l
    from egrctl.a2l_fields import Doc, Leaf

    real = a2l.telemetry_leaves
    dtc = 'P0409 EGR position sensor A stuck: no change while the "back-EMF"\n moves C:\\valve'

    def more():
        bits = {1: dtc, 2: "P1409 erratic: jumps", 4: "P1409 the same code", 8: "no_code: a text"}
        return [
            *real(),
            Leaf(
                "dtc_x", "VALUE", 76, "uint32_t", Doc("", 'bit per DTC: "failed"\r\nsecond line', None, None), bits=bits
            ),
            Leaf("phase_x", "VALUE", 80, "uint8_t", Doc("", "phase", None, None), values={0: 'say "hi"', 1: "a: b"}),
        ]

    monkeypatch.setattr(a2l, "telemetry_leaves", more)
    text = a2l.render()
    desc = r'"dtc_x bit 0x1: P0409 EGR position sensor A stuck: no change while the \"back-EMF\" moves C:\\valve"'
    assert f"/begin MEASUREMENT dtc_x.P0409 {desc} ULONG" in text
    assert r'/begin MEASUREMENT dtc_x "bit per DTC: \"failed\" second line" ULONG' in text
    assert "/begin MEASUREMENT dtc_x.P1409 " in text and "/begin MEASUREMENT dtc_x.bit2 " in text  # a code twice
    assert "/begin MEASUREMENT dtc_x.bit3 " in text  # "no_code:" is no identifier
    assert r'TAB_VERB 2 0 "say \"hi\"" 1 "a: b"' in text
    (tmp_path / "t.a2l").write_text(text)
    r = subprocess.run([a2ltool(), str(tmp_path / "t.a2l"), "--check", "--strict"], capture_output=True, text=True)
    assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr
    r = subprocess.run(  # a2ltool's parse, written back: the same strings
        [a2ltool(), str(tmp_path / "t.a2l"), "--output", str(tmp_path / "back.a2l")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    back = (tmp_path / "back.a2l").read_text()
    assert desc in back and r'"say \"hi\""' in back
    # and a text in a name is refused before a2ltool sees it
    with pytest.raises(EgrctlError, match="MEASUREMENT 'dtc_x.P0409 EGR.*not an A2L identifier"):
        a2l._check_names(['/begin MEASUREMENT dtc_x.P0409 EGR position sensor A stuck: no change "d" ULONG'])


def test_the_image_as_check_target_builds_it_gives_the_same_a2l(built, tmp_path):
    """--elf: the product image without debug information (check_target.sh's) and the one
    egrctl builds have the same symbols, so the same A2L."""
    from egrctl.a2l_build import build_image

    elf = build_image(tmp_path, lto=True, debug=False)
    generate(elf, built[0].parent / "build" / "egrfw_target_layout.elf", tmp_path / "e.a2l")
    this, that = (tmp_path / "e.a2l").read_text(), built[0].read_text()
    assert f"for egrfw_target_nodebug.elf sha256 {hashlib.sha256(elf.read_bytes()).hexdigest()}" in this
    header = re.compile(r"/begin HEADER .*\n")  # names the image
    assert header.sub("", this) == header.sub("", that)
    r = egrctl("a2l", "--elf", str(tmp_path / "missing.elf"), "--out", str(tmp_path / "m.a2l"))
    assert r.returncode != 0 and "missing.elf: no such file" in r.stderr


def test_a_layout_difference_between_host_and_target_is_refused(built):
    """egrctl compares the target's offsets (a2ltool, from the DWARF) with the host's (cffi)."""
    from egrctl.a2l import _check_layout

    text = built[0].read_text()
    _check_layout(text)
    addr = addresses(text)["prec_lag_s"][1]
    moved = text.replace(f"ECU_ADDRESS 0x{addr:X}\n", f"ECU_ADDRESS 0x{addr + 8:X}\n", 1)
    with pytest.raises(EgrctlError, match=r"ctrl\.tlm\.prec_lag_s: offset \d+ in the ELF but \d+ on the host"):
        _check_layout(moved)


def test_every_item_lies_in_its_memory_segment(built):
    """The calibration (flash) and the controller instance (RAM) as MEMORY_SEGMENTs, with the
    symbols' sizes: every CHARACTERISTIC and AXIS_PTS in the first, every MEASUREMENT in the second."""
    text = built[0].read_text()
    seg = {
        m.group(1): (int(m.group(2), 16), int(m.group(3), 16))
        for m in re.finditer(r"/begin MEMORY_SEGMENT (\w+) \"[^\"]*\" \w+ \w+ \w+ (0x[0-9A-F]+) (0x[0-9A-F]+)", text)
    }
    assert seg["calibration"][1] == ffi.sizeof("egrfw_ctrl_cfg_t")
    outside = []
    for name, (block, addr, _) in addresses(text).items():
        start, size = seg["controller" if block == "MEASUREMENT" else "calibration"]
        if not start <= addr < start + size:
            outside.append(name)
    assert outside == []
