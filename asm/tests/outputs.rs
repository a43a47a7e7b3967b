//! One golden file per output format (in `tests/golden/`), and checks by outside tools:
//! `objcopy` (binutils) and `srec_cat` (srecord) read the byte-wide Intel HEX back to the raw
//! binary's bytes, and `iverilog` loads the `$readmemh`/`$readmemb` files into a 96-bit memory
//! and prints the same words. A missing tool fails the test, naming its Debian package.
//! `UASM_BLESS=1 cargo test -p asm --test outputs` rewrites the golden files.

use asm::output::{self, ihex, listing, prom, readmem};
use asm::{Assembly, MemorySources, Options, assemble};
use std::path::{Path, PathBuf};
use std::process::Command;

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden");

fn golden_program() -> Assembly {
    let text = std::fs::read_to_string(Path::new(GOLDEN).join("program.uasm"))
        .expect("the golden program");
    let files = MemorySources::new().with("program.uasm", text);
    assemble(&files, Path::new("program.uasm"), &Options::default())
        .unwrap_or_else(|e| panic!("{}", e.render(false)))
}

/// Compares with (or, under UASM_BLESS=1, writes) a golden file.
fn golden(name: &str, actual: &[u8]) {
    let path = Path::new(GOLDEN).join(name);
    if std::env::var_os("UASM_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UASM_BLESS=1 writes it)", path.display()));
    if expected != actual {
        let shown = |b: &[u8]| {
            String::from_utf8_lossy(b)
                .chars()
                .take(2000)
                .collect::<String>()
        };
        panic!(
            "{} differs from the writer's output (UASM_BLESS=1 rewrites it)\n--- expected\n{}\n--- actual\n{}",
            path.display(),
            shown(&expected),
            shown(actual)
        );
    }
}

fn prom_options() -> prom::PromOptions {
    prom::PromOptions {
        depth: 64,
        invert_active_low: true,
        fill: prom::PromFill::Raw(0xFF),
        name_stem: "program".into(),
        ..prom::PromOptions::default()
    }
}

#[test]
fn every_format_matches_its_golden_file() {
    let asm = golden_program();
    golden("program.bin", &output::binary(&asm.image));
    golden("program.hex", ihex::words(&asm.image).as_bytes());
    golden(
        "program.bytes.hex",
        ihex::bytes(&asm.image, &ihex::HexOptions::default()).as_bytes(),
    );
    golden("program.memh", readmem::hex(&asm.image).as_bytes());
    golden("program.memb", readmem::bin(&asm.image).as_bytes());
    golden("program.lst", listing::listing(&asm).as_bytes());
    golden(
        "program.symbols.json",
        output::symbol_map_json(&asm.symbols).as_bytes(),
    );
    golden("program.table03.bin", &output::table_binary(&asm.tables[0]));
    let set = prom::split(&asm.image, &prom_options()).unwrap();
    for f in &set.files {
        golden(&format!("proms/{}", f.name), &f.contents);
    }
    golden("proms/program.proms.txt", set.manifest.as_bytes());
    let nibbles = prom::PromOptions {
        width: prom::ChipWidth::Nibble,
        order: prom::ChipOrder::MsbFirst,
        ..prom::PromOptions::default()
    };
    golden(
        "program.nibble-proms.txt",
        prom::split(&asm.image, &nibbles)
            .unwrap()
            .manifest
            .as_bytes(),
    );
}

#[test]
fn the_symbol_map_reads_back() {
    let asm = golden_program();
    let json = output::symbol_map_json(&asm.symbols);
    let back: isa::image::SymbolMap = serde_json::from_str(&json).unwrap();
    assert_eq!(back, asm.symbols);
    assert_eq!(back.address_of("main"), Some(0x20));
    assert_eq!(back.address_of("reset.loop"), Some(3));
    assert_eq!(back.programmed, vec![(0, 6), (0x20, 0x24), (0x30, 0x31)]);
}

#[test]
fn prom_split_puts_every_bit_in_one_chip_and_inverts_active_low_bits() {
    let asm = golden_program();
    for width in [prom::ChipWidth::Byte, prom::ChipWidth::Nibble] {
        for order in [prom::ChipOrder::LsbFirst, prom::ChipOrder::MsbFirst] {
            let o = prom::PromOptions {
                width,
                order,
                invert_active_low: true,
                depth: 64,
                ..prom::PromOptions::default()
            };
            let set = prom::split(&asm.image, &o).unwrap();
            let mut bits: Vec<u32> = set.files.iter().flat_map(|f| f.bits.clone()).collect();
            bits.sort();
            assert_eq!(bits, (0..isa::microword::WORD_BITS).collect::<Vec<_>>());
            let low = prom::active_low_mask();
            // Reassemble word 2 from the chips and undo the inversion.
            let mut w: u128 = 0;
            for f in &set.files {
                for (i, &b) in f.bits.iter().enumerate() {
                    w |= u128::from((f.contents[2] >> i) & 1) << b;
                }
            }
            assert_eq!(w ^ low, asm.image.get(2).unwrap().0);
        }
    }
    assert!(
        prom::split(
            &asm.image,
            &prom::PromOptions {
                order: prom::ChipOrder::Custom(vec![0, 0]),
                ..prom_options()
            }
        )
        .is_err()
    );
}

/// A scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uasm-outputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs an outside tool; fails naming the Debian package when the tool is missing.
fn run(tool: &str, package: &str, args: &[&str], dir: &Path) -> String {
    let out = Command::new(tool).args(args).current_dir(dir).output().unwrap_or_else(|e| {
        panic!("`{tool}` could not run ({e}): install the Debian package `{package}` (apt-get install -y {package})")
    });
    assert!(
        out.status.success(),
        "{tool} {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The raw binary's bytes where the image is programmed, zero in the holes (as objcopy and
/// srec_cat fill them).
fn binary_with_zero_holes(asm: &Assembly) -> Vec<u8> {
    let mut b = output::binary(&asm.image);
    let programmed = asm.image.programmed_ranges();
    for (i, byte) in b.iter_mut().enumerate() {
        let word = i / isa::image::WORD_BYTES;
        if !programmed.iter().any(|&(s, e)| (s..e).contains(&word)) {
            *byte = 0;
        }
    }
    b
}

fn gap_free_program() -> Assembly {
    let mut text = String::new();
    for i in 0..300 {
        text.push_str(&format!(
            "imm={} b={} src=DZ dst=RAMF seq=CJP ba={}\n",
            i * 97 % 65536,
            i % 16,
            (i * 7) % 300
        ));
    }
    let files = MemorySources::new().with("g.uasm", text);
    assemble(&files, Path::new("g.uasm"), &Options::default()).unwrap()
}

#[test]
fn objcopy_and_srec_cat_read_the_byte_wide_hex_back() {
    for (name, asm) in [
        ("golden", golden_program()),
        ("gap-free", gap_free_program()),
    ] {
        let dir = scratch(&format!("hex-{name}"));
        std::fs::write(
            dir.join("p.hex"),
            ihex::bytes(&asm.image, &ihex::HexOptions::default()),
        )
        .unwrap();
        let want = binary_with_zero_holes(&asm);
        run(
            "objcopy",
            "binutils",
            &["-I", "ihex", "-O", "binary", "p.hex", "objcopy.bin"],
            &dir,
        );
        assert_eq!(
            std::fs::read(dir.join("objcopy.bin")).unwrap(),
            want,
            "{name}: objcopy"
        );
        run(
            "srec_cat",
            "srecord",
            &["p.hex", "-Intel", "-o", "srec.bin", "-Binary"],
            &dir,
        );
        assert_eq!(
            std::fs::read(dir.join("srec.bin")).unwrap(),
            want,
            "{name}: srec_cat"
        );
        if name == "gap-free" {
            assert_eq!(want, output::binary(&asm.image));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn iverilog_loads_the_memory_files() {
    let asm = golden_program();
    let dir = scratch("iverilog");
    std::fs::write(dir.join("p.memh"), readmem::hex(&asm.image)).unwrap();
    std::fs::write(dir.join("p.memb"), readmem::bin(&asm.image)).unwrap();
    let n = asm.image.len();
    let bench = format!(
        "module tb;\n  reg [95:0] romh [0:4095];\n  reg [95:0] romb [0:4095];\n  integer i;\n  initial begin\n    \
         $readmemh(\"p.memh\", romh);\n    $readmemb(\"p.memb\", romb);\n    for (i = 0; i < {n}; i = i + 1)\n      \
         $display(\"%h %h\", romh[i], romb[i]);\n    $finish;\n  end\nendmodule\n"
    );
    std::fs::write(dir.join("tb.v"), bench).unwrap();
    run("iverilog", "iverilog", &["-o", "tb.vvp", "tb.v"], &dir);
    let out = run("vvp", "iverilog", &["-n", "tb.vvp"], &dir);
    let lines: Vec<&str> = out.lines().filter(|l| l.len() == 49).collect();
    assert_eq!(lines.len(), n, "{out}");
    for (a, line) in lines.iter().enumerate() {
        let (h, b) = line.split_once(' ').unwrap();
        assert_eq!(h, b, "word {a}: $readmemh and $readmemb disagree");
        match asm.image.get(a) {
            Some(w) => assert_eq!(u128::from_str_radix(h, 16).unwrap(), w.0, "word {a}"),
            None => assert!(
                h.chars().all(|c| c == 'x'),
                "hole {a} should stay unloaded: {h}"
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
