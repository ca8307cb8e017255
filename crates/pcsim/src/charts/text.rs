//! Text: XML escaping (the workspace's one escape, from the FMU crate), number formatting for
//! labels, and a conservative estimate of the width a string takes when rendered, from the
//! advance widths of DejaVu Sans (the first font the charts ask for, and among the widest common
//! sans-serif fonts: Arial and Helvetica, the fallbacks, are narrower, so an estimate made for
//! DejaVu Sans holds for them too).

/// The font list every text element asks for.
pub const FONT_FAMILY: &str = "DejaVu Sans, Arial, Helvetica, sans-serif";

/// Ascent of DejaVu Sans above the baseline, em (hhea ascender 1901/2048, rounded up).
pub const ASCENT_EM: f64 = 0.93;
/// Descent of DejaVu Sans below the baseline, em (hhea descender 483/2048, rounded up).
pub const DESCENT_EM: f64 = 0.24;

pub use pcsim_fmu::model::xml_escape;

/// Advance width of one character in em, regular or bold. Characters outside the table count
/// as 1.0 em (1.1 em bold), wider than any ASCII glyph of the font; combining marks count 0.
pub fn advance_em(c: char, bold: bool) -> f64 {
    let u = c as u32;
    if (32..=126).contains(&u) {
        let i = (u - 32) as usize;
        let v = if bold {
            ASCII_BOLD[i]
        } else {
            ASCII_REGULAR[i]
        };
        return v as f64 / 1000.0;
    }
    if (0x300..0x370).contains(&u) {
        return 0.0;
    }
    match OTHER.binary_search_by(|e| e.0.cmp(&c)) {
        Ok(i) => (if bold { OTHER[i].2 } else { OTHER[i].1 }) as f64 / 1000.0,
        Err(_) => {
            if bold {
                1.1
            } else {
                1.0
            }
        }
    }
}

/// Safety factor on the summed advances: Chromium's rendered lengths of the 1036 text elements
/// of every figure type were within −0.016 px and +4.2 % of the plain sum (DejaVu Sans 2.37), so
/// 2 % more is never narrower than the rendering (`tests/figures.rs` checks it in Chromium).
pub const WIDTH_MARGIN: f64 = 1.02;

/// Estimated width in px of `s` at font size `size` px: DejaVu Sans advances, rounded up per
/// character, times [`WIDTH_MARGIN`], so never below the rendered width in that font or in the
/// narrower fallbacks.
pub fn text_width(s: &str, size: f64, bold: bool) -> f64 {
    s.chars().map(|c| advance_em(c, bold)).sum::<f64>() * size * WIDTH_MARGIN
}

/// Splits `s` at spaces into lines no wider than `max_w` px at `size` (a word wider than
/// `max_w` gets a line of its own). Always at least one line.
pub fn wrap(s: &str, size: f64, bold: bool, max_w: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ') {
        let cand = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && text_width(&cand, size, bold) > max_w {
            lines.push(std::mem::take(&mut cur));
            cur = word.to_string();
        } else {
            cur = cand;
        }
    }
    lines.push(cur);
    lines
}

/// As [`wrap`], but when more than one line is needed the lines are balanced (each about the
/// same width), so a two-line axis label does not end in a lone word.
pub fn wrap_balanced(s: &str, size: f64, bold: bool, max_w: f64) -> Vec<String> {
    let first = wrap(s, size, bold, max_w);
    if first.len() < 2 {
        return first;
    }
    let total = text_width(s, size, bold);
    let mut target = total / first.len() as f64;
    while target <= max_w {
        let lines = wrap(s, size, bold, target);
        if lines.len() <= first.len() {
            return lines;
        }
        target += size;
    }
    first
}

/// Replaces a leading ASCII hyphen-minus of a number by the minus sign U+2212 (typeset labels).
pub fn minus(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// A number with at most `max_dec` decimals, trailing zeros removed, minus sign U+2212.
pub fn trim_num(v: f64, max_dec: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    let s = format!("{v:.max_dec$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        minus(s)
    }
}

/// `10` with a superscript exponent (`10⁻³`), for log-axis labels.
pub fn pow10_label(k: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if k < 0 {
        s.push('⁻');
    }
    for d in k.unsigned_abs().to_string().chars() {
        s.push(SUP[d.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

// Generated from DejaVu Sans 2.37 (DejaVuSans.ttf, DejaVuSans-Bold.ttf): advance widths in
// thousandths of an em, rounded up. ASCII 32..=126, then a sorted table of other characters.
const ASCII_REGULAR: [u16; 95] = [
    318, 401, 460, 838, 637, 951, 780, 275, 391, 391, 500, 838, 318, 361, 318, 337, 637, 637, 637,
    637, 637, 637, 637, 637, 637, 637, 337, 337, 838, 838, 838, 531, 1000, 685, 687, 699, 771, 632,
    576, 775, 752, 295, 295, 656, 558, 863, 749, 788, 604, 788, 695, 635, 611, 732, 685, 989, 686,
    611, 686, 391, 337, 391, 838, 500, 500, 613, 635, 550, 635, 616, 353, 635, 634, 278, 278, 580,
    278, 975, 634, 612, 635, 635, 412, 521, 393, 634, 592, 818, 592, 592, 525, 637, 337, 637, 838,
];

const ASCII_BOLD: [u16; 95] = [
    349, 457, 521, 838, 696, 1002, 873, 307, 458, 458, 523, 838, 380, 416, 380, 366, 696, 696, 696,
    696, 696, 696, 696, 696, 696, 696, 400, 400, 838, 838, 838, 581, 1000, 774, 763, 734, 831, 684,
    684, 821, 837, 373, 373, 775, 638, 996, 837, 851, 733, 851, 771, 721, 683, 813, 774, 1104, 771,
    725, 726, 458, 366, 458, 838, 500, 500, 675, 716, 593, 716, 679, 436, 716, 712, 343, 343, 666,
    343, 1042, 712, 688, 716, 716, 494, 596, 479, 712, 652, 924, 646, 652, 583, 712, 366, 712, 838,
];

const OTHER: [(char, u16, u16); 203] = [
    ('\u{00a0}', 318, 349),
    ('\u{00a1}', 401, 457),
    ('\u{00a2}', 637, 696),
    ('\u{00a3}', 637, 696),
    ('\u{00a4}', 637, 637),
    ('\u{00a5}', 637, 696),
    ('\u{00a6}', 337, 366),
    ('\u{00a7}', 500, 500),
    ('\u{00a8}', 500, 500),
    ('\u{00a9}', 1000, 1000),
    ('\u{00aa}', 472, 564),
    ('\u{00ab}', 612, 646),
    ('\u{00ac}', 838, 838),
    ('\u{00ad}', 361, 416),
    ('\u{00ae}', 1000, 1000),
    ('\u{00af}', 500, 500),
    ('\u{00b0}', 500, 500),
    ('\u{00b1}', 838, 838),
    ('\u{00b2}', 401, 438),
    ('\u{00b3}', 401, 438),
    ('\u{00b4}', 500, 500),
    ('\u{00b5}', 637, 736),
    ('\u{00b6}', 637, 637),
    ('\u{00b7}', 318, 380),
    ('\u{00b8}', 500, 500),
    ('\u{00b9}', 401, 438),
    ('\u{00ba}', 472, 564),
    ('\u{00bb}', 612, 646),
    ('\u{00bc}', 970, 1036),
    ('\u{00bd}', 970, 1036),
    ('\u{00be}', 970, 1036),
    ('\u{00bf}', 531, 581),
    ('\u{00c0}', 685, 774),
    ('\u{00c1}', 685, 774),
    ('\u{00c2}', 685, 774),
    ('\u{00c3}', 685, 774),
    ('\u{00c4}', 685, 774),
    ('\u{00c5}', 685, 774),
    ('\u{00c6}', 975, 1085),
    ('\u{00c7}', 699, 734),
    ('\u{00c8}', 632, 684),
    ('\u{00c9}', 632, 684),
    ('\u{00ca}', 632, 684),
    ('\u{00cb}', 632, 684),
    ('\u{00cc}', 295, 373),
    ('\u{00cd}', 295, 373),
    ('\u{00ce}', 295, 373),
    ('\u{00cf}', 295, 373),
    ('\u{00d0}', 775, 838),
    ('\u{00d1}', 749, 837),
    ('\u{00d2}', 788, 851),
    ('\u{00d3}', 788, 851),
    ('\u{00d4}', 788, 851),
    ('\u{00d5}', 788, 851),
    ('\u{00d6}', 788, 851),
    ('\u{00d7}', 838, 838),
    ('\u{00d8}', 788, 851),
    ('\u{00d9}', 732, 813),
    ('\u{00da}', 732, 813),
    ('\u{00db}', 732, 813),
    ('\u{00dc}', 732, 813),
    ('\u{00dd}', 611, 725),
    ('\u{00de}', 605, 738),
    ('\u{00df}', 630, 720),
    ('\u{00e0}', 613, 675),
    ('\u{00e1}', 613, 675),
    ('\u{00e2}', 613, 675),
    ('\u{00e3}', 613, 675),
    ('\u{00e4}', 613, 675),
    ('\u{00e5}', 613, 675),
    ('\u{00e6}', 982, 1048),
    ('\u{00e7}', 550, 593),
    ('\u{00e8}', 616, 679),
    ('\u{00e9}', 616, 679),
    ('\u{00ea}', 616, 679),
    ('\u{00eb}', 616, 679),
    ('\u{00ec}', 278, 343),
    ('\u{00ed}', 278, 343),
    ('\u{00ee}', 278, 343),
    ('\u{00ef}', 278, 343),
    ('\u{00f0}', 612, 688),
    ('\u{00f1}', 634, 712),
    ('\u{00f2}', 612, 688),
    ('\u{00f3}', 612, 688),
    ('\u{00f4}', 612, 688),
    ('\u{00f5}', 612, 688),
    ('\u{00f6}', 612, 688),
    ('\u{00f7}', 838, 838),
    ('\u{00f8}', 612, 688),
    ('\u{00f9}', 634, 712),
    ('\u{00fa}', 634, 712),
    ('\u{00fb}', 634, 712),
    ('\u{00fc}', 634, 712),
    ('\u{00fd}', 592, 652),
    ('\u{00fe}', 635, 716),
    ('\u{00ff}', 592, 652),
    ('\u{0303}', 0, 0),
    ('\u{0391}', 685, 774),
    ('\u{0392}', 687, 763),
    ('\u{0393}', 558, 638),
    ('\u{0394}', 685, 774),
    ('\u{0395}', 632, 684),
    ('\u{0396}', 686, 726),
    ('\u{0397}', 752, 837),
    ('\u{0398}', 788, 851),
    ('\u{0399}', 295, 373),
    ('\u{039a}', 656, 775),
    ('\u{039b}', 685, 774),
    ('\u{039c}', 863, 996),
    ('\u{039d}', 749, 837),
    ('\u{039e}', 632, 632),
    ('\u{039f}', 788, 851),
    ('\u{03a0}', 752, 837),
    ('\u{03a1}', 604, 733),
    ('\u{03a3}', 632, 684),
    ('\u{03a4}', 611, 683),
    ('\u{03a5}', 611, 725),
    ('\u{03a6}', 788, 851),
    ('\u{03a7}', 686, 771),
    ('\u{03a8}', 788, 850),
    ('\u{03a9}', 765, 851),
    ('\u{03aa}', 295, 373),
    ('\u{03ab}', 611, 725),
    ('\u{03ac}', 660, 688),
    ('\u{03ad}', 541, 557),
    ('\u{03ae}', 634, 712),
    ('\u{03af}', 339, 390),
    ('\u{03b0}', 579, 676),
    ('\u{03b1}', 660, 688),
    ('\u{03b2}', 639, 716),
    ('\u{03b3}', 592, 682),
    ('\u{03b4}', 612, 688),
    ('\u{03b5}', 541, 557),
    ('\u{03b6}', 544, 591),
    ('\u{03b7}', 634, 712),
    ('\u{03b8}', 612, 688),
    ('\u{03b9}', 339, 390),
    ('\u{03ba}', 590, 711),
    ('\u{03bb}', 592, 633),
    ('\u{03bc}', 637, 736),
    ('\u{03bd}', 559, 682),
    ('\u{03be}', 558, 591),
    ('\u{03bf}', 612, 688),
    ('\u{03c0}', 603, 792),
    ('\u{03c1}', 635, 716),
    ('\u{03c2}', 587, 593),
    ('\u{03c3}', 634, 779),
    ('\u{03c4}', 603, 639),
    ('\u{03c5}', 579, 676),
    ('\u{03c6}', 660, 783),
    ('\u{03c7}', 578, 646),
    ('\u{03c8}', 660, 794),
    ('\u{03c9}', 838, 870),
    ('\u{1d4f}', 426, 488),
    ('\u{1ebd}', 616, 679),
    ('\u{1ef9}', 592, 652),
    ('\u{2013}', 500, 500),
    ('\u{2014}', 1000, 1000),
    ('\u{2026}', 1000, 1000),
    ('\u{2032}', 228, 264),
    ('\u{2033}', 374, 447),
    ('\u{2070}', 401, 438),
    ('\u{2074}', 401, 438),
    ('\u{2075}', 401, 438),
    ('\u{2076}', 401, 438),
    ('\u{2077}', 401, 438),
    ('\u{2078}', 401, 438),
    ('\u{2079}', 401, 438),
    ('\u{207a}', 528, 528),
    ('\u{207b}', 528, 528),
    ('\u{2080}', 401, 438),
    ('\u{2081}', 401, 438),
    ('\u{2082}', 401, 438),
    ('\u{2083}', 401, 438),
    ('\u{2084}', 401, 438),
    ('\u{2085}', 401, 438),
    ('\u{2086}', 401, 438),
    ('\u{2087}', 401, 438),
    ('\u{2088}', 401, 438),
    ('\u{2089}', 401, 438),
    ('\u{2190}', 838, 838),
    ('\u{2192}', 838, 838),
    ('\u{21c4}', 838, 838),
    ('\u{2202}', 518, 544),
    ('\u{2205}', 872, 857),
    ('\u{2208}', 872, 897),
    ('\u{2212}', 838, 838),
    ('\u{221a}', 638, 667),
    ('\u{221e}', 834, 834),
    ('\u{2248}', 838, 838),
    ('\u{2264}', 838, 838),
    ('\u{2265}', 838, 838),
    ('\u{25a0}', 945, 945),
    ('\u{25a1}', 945, 945),
    ('\u{25b2}', 770, 770),
    ('\u{25b3}', 770, 770),
    ('\u{25bc}', 770, 770),
    ('\u{25bd}', 770, 770),
    ('\u{25c6}', 770, 770),
    ('\u{25c7}', 770, 770),
    ('\u{25cb}', 873, 873),
    ('\u{25cf}', 873, 873),
    ('\u{2715}', 838, 838),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_follow_the_font() {
        // DejaVu Sans: 'i' 0.278 em, 'm' 0.974 em, digits 0.636 em.
        assert!((text_width("i", 10.0, false) - 2.78 * WIDTH_MARGIN).abs() < 1e-9);
        assert!((text_width("m", 10.0, false) - 9.75 * WIDTH_MARGIN).abs() < 1e-9);
        assert!((text_width("10", 10.0, false) - 12.74 * WIDTH_MARGIN).abs() < 1e-9);
        assert!(text_width("W", 10.0, true) > text_width("W", 10.0, false));
        assert_eq!(advance_em('\u{303}', false), 0.0);
        assert_eq!(advance_em('漢', false), 1.0);
        assert!(OTHER.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn wrapping_and_numbers() {
        assert_eq!(wrap("a b c", 10.0, false, 1.0), vec!["a", "b", "c"]);
        assert_eq!(wrap("a b c", 10.0, false, 1000.0), vec!["a b c"]);
        assert_eq!(trim_num(-2.50, 3), "\u{2212}2.5");
        assert_eq!(trim_num(-0.0001, 3), "0");
        assert_eq!(trim_num(120.0, 2), "120");
        assert_eq!(pow10_label(-3), "10⁻³");
        assert_eq!(pow10_label(12), "10¹²");
        assert_eq!(
            xml_escape("a<b & \"c\"'"),
            "a&lt;b &amp; &quot;c&quot;&apos;"
        );
    }
}
