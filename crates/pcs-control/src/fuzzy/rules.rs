//! Linguistic terms and rule tables (data, parseable from text so a scenario can add one).

use crate::ControlError;

/// The seven linguistic terms of every universe, from negative big to positive big.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Term {
    /// Negative big.
    NB,
    /// Negative medium.
    NM,
    /// Negative small.
    NS,
    /// Zero.
    ZO,
    /// Positive small.
    PS,
    /// Positive medium.
    PM,
    /// Positive big.
    PB,
}

impl Term {
    /// All terms in universe order NB..PB (the row/column order of a [`RuleTable`]).
    pub const ALL: [Term; 7] = [
        Term::NB,
        Term::NM,
        Term::NS,
        Term::ZO,
        Term::PS,
        Term::PM,
        Term::PB,
    ];

    /// Position in [`Term::ALL`] (0 for NB … 6 for PB).
    #[inline]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The two-letter name.
    pub fn name(self) -> &'static str {
        match self {
            Term::NB => "NB",
            Term::NM => "NM",
            Term::NS => "NS",
            Term::ZO => "ZO",
            Term::PS => "PS",
            Term::PM => "PM",
            Term::PB => "PB",
        }
    }

    /// Parses a two-letter name, case-insensitive (`ZE` and `Z0` are accepted for ZO).
    pub fn parse(s: &str) -> Option<Term> {
        let t = match s.to_ascii_uppercase().as_str() {
            "NB" => Term::NB,
            "NM" => Term::NM,
            "NS" => Term::NS,
            "ZO" | "ZE" | "Z0" => Term::ZO,
            "PS" => Term::PS,
            "PM" => Term::PM,
            "PB" => Term::PB,
            _ => return None,
        };
        Some(t)
    }
}

impl std::fmt::Display for Term {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A 7×7 rule table for one output: `table[E][EC]`, rows E = NB..PB, columns EC = NB..PB; the
/// cell is the consequent term ("if E is row and EC is column then Δ is cell").
pub type RuleTable = [[Term; 7]; 7];

const TERMS_RANGE: &str = "one of NB NM NS ZO PS PM PB";

/// Parses a table from its one-line text form: seven rows separated by `/`, each of seven
/// whitespace-separated terms, e.g. `"PB PB PM PM PS ZO ZO / PB PB PM PS PS ZO NS / …"`.
/// `name` is the scenario key, used in errors (e.g. `control.rules.dkp`).
pub fn parse_rule_table(name: &str, text: &str) -> Result<RuleTable, ControlError> {
    let rows: Vec<&str> = text.split('/').collect();
    parse_rule_rows(name, &rows)
}

/// Parses a table from seven row strings of seven terms each (rows E = NB..PB).
/// An error names the row and column (as `name[E=NM][EC=PS]`), the token and the valid terms.
pub fn parse_rule_rows<S: AsRef<str>>(name: &str, rows: &[S]) -> Result<RuleTable, ControlError> {
    ControlError::check(
        rows.len() == 7,
        format_args!("{name} (number of rows)"),
        rows.len(),
        "exactly 7 rows (E = NB..PB)",
    )?;
    let mut t = [[Term::ZO; 7]; 7];
    for (r, row) in rows.iter().enumerate() {
        let tokens: Vec<&str> = row.as_ref().split_whitespace().collect();
        ControlError::check(
            tokens.len() == 7,
            format_args!("{name}[E={}] (number of columns)", Term::ALL[r]),
            tokens.len(),
            "exactly 7 terms per row (EC = NB..PB)",
        )?;
        for (c, tok) in tokens.iter().enumerate() {
            t[r][c] = Term::parse(tok).ok_or_else(|| {
                ControlError::out_of_range(
                    &format!(
                        "{name}[E={}][EC={}] (row {}, column {})",
                        Term::ALL[r],
                        Term::ALL[c],
                        r + 1,
                        c + 1
                    ),
                    tok,
                    TERMS_RANGE,
                )
            })?;
        }
    }
    Ok(t)
}

/// The one-line text form read by [`parse_rule_table`].
pub fn format_rule_table(t: &RuleTable) -> String {
    t.iter()
        .map(|row| row.iter().map(|x| x.name()).collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The three rule tables of a fuzzy PID (outputs ΔKp, ΔKi, ΔKd).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RuleBase {
    /// Table for ΔKp.
    pub dkp: RuleTable,
    /// Table for ΔKi.
    pub dki: RuleTable,
    /// Table for ΔKd.
    pub dkd: RuleTable,
}

use Term::{NB, NM, NS, PB, PM, PS, ZO};

const TRAD_DKP: RuleTable = [
    [PB, PB, PM, PM, PS, ZO, ZO],
    [PB, PB, PM, PS, PS, ZO, NS],
    [PM, PM, PM, PS, ZO, NS, NS],
    [PM, PM, PS, ZO, NS, NM, NM],
    [PS, PS, ZO, NS, NS, NM, NM],
    [PS, ZO, NS, NM, NM, NM, NB],
    [ZO, ZO, NM, NM, NM, NB, NB],
];
const TRAD_DKI: RuleTable = [
    [NB, NB, NM, NM, NS, ZO, ZO],
    [NB, NB, NM, NS, NS, ZO, ZO],
    [NB, NM, NS, NS, ZO, PS, PS],
    [NM, NM, NS, ZO, PS, PM, PM],
    [NM, NS, ZO, PS, PS, PM, PB],
    [ZO, ZO, PS, PS, PM, PB, PB],
    [ZO, ZO, PS, PM, PM, PB, PB],
];
const TRAD_DKD: RuleTable = [
    [PS, NS, NB, NB, NB, NM, PS],
    [PS, NS, NB, NM, NM, NS, ZO],
    [ZO, NS, NM, NM, NS, NS, ZO],
    [ZO, NS, NS, NS, NS, NS, ZO],
    [ZO, ZO, ZO, ZO, ZO, ZO, ZO],
    [PB, NS, PS, PS, PS, PS, PB],
    [PB, PM, PM, PM, PS, PS, PB],
];

// The paper's Table 1, split into its three entries per cell (ΔKp/ΔKi/ΔKd).
const IMPR_DKP: RuleTable = [
    [PB, PB, PB, PM, PB, PB, PB],
    [PB, PB, PM, PM, PM, PM, PS],
    [PM, PM, PM, PS, PS, PS, PS],
    [PM, PM, PS, ZO, PS, PM, PM],
    [PS, PS, ZO, PS, PS, PM, PM],
    [PM, PM, PS, PS, PM, PM, PB],
    [PB, PB, PB, PM, PM, PB, PB],
];
// Its ΔKi table is the traditional one.
const IMPR_DKI: RuleTable = TRAD_DKI;
// Its ΔKd table is the traditional one but for E = PM, EC = NM (row 6, column 2): PS, not NS.
const IMPR_DKD: RuleTable = {
    let mut t = TRAD_DKD;
    t[5][1] = PS;
    t
};

impl RuleBase {
    /// The traditional tables of Liu Jinkun, *Advanced PID Control and MATLAB Simulation*
    /// (typed from the book). They are written for the error `e = r − y`.
    pub fn traditional() -> Self {
        RuleBase {
            dkp: TRAD_DKP,
            dki: TRAD_DKI,
            dkd: TRAD_DKD,
        }
    }

    /// The paper's Table 1 ("improved fuzzy rules"), each cell read as ΔKp/ΔKi/ΔKd, typed
    /// verbatim. Its ΔKi table equals the traditional one; its ΔKd table equals the traditional
    /// one except at E = PM, EC = NM (PS here, NS in the traditional table), kept as printed.
    pub fn improved() -> Self {
        RuleBase {
            dkp: IMPR_DKP,
            dki: IMPR_DKI,
            dkd: IMPR_DKD,
        }
    }

    /// Builds a rule base from the text forms of its three tables (see [`parse_rule_table`]);
    /// errors name `control.rules.dkp`, `control.rules.dki` or `control.rules.dkd`.
    pub fn try_from_text(dkp: &str, dki: &str, dkd: &str) -> Result<Self, ControlError> {
        Ok(RuleBase {
            dkp: parse_rule_table("control.rules.dkp", dkp)?,
            dki: parse_rule_table("control.rules.dki", dki)?,
            dkd: parse_rule_table("control.rules.dkd", dkd)?,
        })
    }

    /// The table of output `k` (0 = ΔKp, 1 = ΔKi, 2 = ΔKd); `None` for other `k`.
    pub fn table(&self, k: usize) -> Option<&RuleTable> {
        match k {
            0 => Some(&self.dkp),
            1 => Some(&self.dki),
            2 => Some(&self.dkd),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's Table 1 as printed, cell by cell.
    const TABLE1: [&str; 7] = [
        "PB/NB/PS PB/NB/NS PB/NM/NB PM/NM/NB PB/NS/NB PB/ZO/NM PB/ZO/PS",
        "PB/NB/PS PB/NB/NS PM/NM/NB PM/NS/NM PM/NS/NM PM/ZO/NS PS/ZO/ZO",
        "PM/NB/ZO PM/NM/NS PM/NS/NM PS/NS/NM PS/ZO/NS PS/PS/NS PS/PS/ZO",
        "PM/NM/ZO PM/NM/NS PS/NS/NS ZO/ZO/NS PS/PS/NS PM/PM/NS PM/PM/ZO",
        "PS/NM/ZO PS/NS/ZO ZO/ZO/ZO PS/PS/ZO PS/PS/ZO PM/PM/ZO PM/PB/ZO",
        "PM/ZO/PB PM/ZO/PS PS/PS/PS PS/PS/PS PM/PM/PS PM/PB/PS PB/PB/PB",
        "PB/ZO/PB PB/ZO/PM PB/PS/PM PM/PM/PM PM/PM/PS PB/PB/PS PB/PB/PB",
    ];

    #[test]
    fn improved_matches_table1_text() {
        let imp = RuleBase::improved();
        for (r, row) in TABLE1.iter().enumerate() {
            for (c, cell) in row.split_whitespace().enumerate() {
                let p: Vec<Term> = cell.split('/').map(|s| Term::parse(s).unwrap()).collect();
                assert_eq!(
                    p,
                    vec![imp.dkp[r][c], imp.dki[r][c], imp.dkd[r][c]],
                    "{r},{c}"
                );
            }
        }
    }

    #[test]
    fn traditional_matches_the_published_table() {
        let dkp = "PB PB PM PM PS ZO ZO / PB PB PM PS PS ZO NS / PM PM PM PS ZO NS NS / \
                   PM PM PS ZO NS NM NM / PS PS ZO NS NS NM NM / PS ZO NS NM NM NM NB / \
                   ZO ZO NM NM NM NB NB";
        let dki = "NB NB NM NM NS ZO ZO / NB NB NM NS NS ZO ZO / NB NM NS NS ZO PS PS / \
                   NM NM NS ZO PS PM PM / NM NS ZO PS PS PM PB / ZO ZO PS PS PM PB PB / \
                   ZO ZO PS PM PM PB PB";
        let dkd = "PS NS NB NB NB NM PS / PS NS NB NM NM NS ZO / ZO NS NM NM NS NS ZO / \
                   ZO NS NS NS NS NS ZO / ZO ZO ZO ZO ZO ZO ZO / PB NS PS PS PS PS PB / \
                   PB PM PM PM PS PS PB";
        assert_eq!(
            RuleBase::try_from_text(dkp, dki, dkd).unwrap(),
            RuleBase::traditional()
        );
    }

    #[test]
    fn text_round_trip() {
        let t = RuleBase::improved().dkp;
        assert_eq!(parse_rule_table("x", &format_rule_table(&t)).unwrap(), t);
        let rows: Vec<String> = format_rule_table(&t)
            .split('/')
            .map(|s| s.to_lowercase())
            .collect();
        assert_eq!(parse_rule_rows("x", &rows).unwrap(), t);
    }

    #[test]
    fn bad_token_names_row_and_column() {
        let mut text = format_rule_table(&RuleBase::traditional().dki);
        // Row 2 (NM), column 4 (ZO) is "NS" in ΔKi: replace that token.
        let mut rows: Vec<String> = text.split('/').map(|s| s.trim().to_string()).collect();
        let mut toks: Vec<&str> = rows[1].split_whitespace().collect();
        toks[3] = "XX";
        rows[1] = toks.join(" ");
        text = rows.join(" / ");
        let msg = parse_rule_table("control.rules.dki", &text)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("control.rules.dki[E=NM][EC=ZO]"), "{msg}");
        assert!(msg.contains("row 2, column 4"), "{msg}");
        assert!(msg.contains("XX"), "{msg}");
        assert!(msg.contains("NB NM NS ZO PS PM PB"), "{msg}");
    }

    #[test]
    fn wrong_shape_is_an_error() {
        assert!(parse_rule_table("t", "PB PB / PB").is_err());
        let six = "PB PB PB PB PB PB";
        let msg = parse_rule_rows("t", &[six; 7]).unwrap_err().to_string();
        assert!(msg.contains("t[E=NB] (number of columns) = 6"), "{msg}");
    }
}
