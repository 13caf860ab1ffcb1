//! Gridworld layouts from ASCII text: one row per line.
//!
//! | char | cell |
//! |---|---|
//! | `S` | the start (exactly one) |
//! | `G` | a goal that can be left again |
//! | `A` | an absorbing goal: reaching it solves the task, but it cannot be left |
//! | `X` | an absorbing cell |
//! | `#` | a wall |
//! | `.` | a free cell |
//!
//! Outside the grid counts as wall. Trailing blank lines and a trailing `\r` are ignored.

use std::fmt;

/// One cell of a layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cell {
    /// A free cell.
    Free,
    /// A wall: moving into it stays put.
    Wall,
    /// The start cell.
    Start,
    /// A goal that can be left.
    Goal,
    /// A goal that cannot be left.
    AbsorbingGoal,
    /// A cell that cannot be left and earns nothing.
    Absorbing,
}

impl Cell {
    fn from_char(c: char) -> Option<Cell> {
        Some(match c {
            '.' => Cell::Free,
            '#' => Cell::Wall,
            'S' => Cell::Start,
            'G' => Cell::Goal,
            'A' => Cell::AbsorbingGoal,
            'X' => Cell::Absorbing,
            _ => return None,
        })
    }

    /// The layout character of this cell.
    pub fn to_char(self) -> char {
        match self {
            Cell::Free => '.',
            Cell::Wall => '#',
            Cell::Start => 'S',
            Cell::Goal => 'G',
            Cell::AbsorbingGoal => 'A',
            Cell::Absorbing => 'X',
        }
    }

    /// A goal of either kind.
    pub fn is_goal(self) -> bool {
        matches!(self, Cell::Goal | Cell::AbsorbingGoal)
    }

    /// A cell that cannot be left.
    pub fn is_absorbing(self) -> bool {
        matches!(self, Cell::Absorbing | Cell::AbsorbingGoal)
    }
}

/// Why a layout text is not a layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LayoutError {
    /// No rows at all.
    Empty,
    /// A row of another width than the first.
    RaggedRow {
        /// 1-based line number.
        line: usize,
        /// Its width.
        width: usize,
        /// The width of the first row.
        expected: usize,
    },
    /// A character that is none of `S G A X # .`.
    UnknownChar {
        /// 1-based line number.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The character.
        found: char,
    },
    /// No `S`.
    NoStart,
    /// More than one `S`.
    TwoStarts {
        /// `(line, column)` of the first two, 1-based.
        first: (usize, usize),
        /// The second.
        second: (usize, usize),
    },
    /// Neither `G` nor `A`.
    NoGoal,
}

impl fmt::Display for LayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LayoutError::Empty => write!(f, "the layout has no rows"),
            LayoutError::RaggedRow {
                line,
                width,
                expected,
            } => write!(
                f,
                "ragged rows: line {line} has {width} cells, the first row has {expected}"
            ),
            LayoutError::UnknownChar { line, column, found } => write!(
                f,
                "unknown character {found:?} at line {line}, column {column} (expected one of S G A X # .)"
            ),
            LayoutError::NoStart => write!(f, "no start cell 'S'"),
            LayoutError::TwoStarts { first, second } => write!(
                f,
                "two start cells 'S': at line {}, column {} and at line {}, column {}",
                first.0, first.1, second.0, second.1
            ),
            LayoutError::NoGoal => write!(f, "no goal cell ('G' or 'A')"),
        }
    }
}

impl std::error::Error for LayoutError {}

/// A parsed layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridLayout {
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major cells; a state is an index into this.
    pub cells: Vec<Cell>,
    /// The start cell's index.
    pub start: usize,
}

/// Fig. 1: absorbing cells near the start, one of them diagonally south-east of it; the goal
/// eight steps away.
const ABSORBING: &str = "\
########
#S....X#
#.X....#
#...X..#
#X....G#
########
";

/// Fig. 2: two goals, exactly one of them absorbing (`A`, three steps from the start; `G`, six).
const TWO_GOALS: &str = "\
########
#...A..#
#.S....#
#......#
#.....G#
########
";

/// The names of the built-in layouts.
pub const BUILTIN_LAYOUTS: [&str; 2] = ["absorbing", "two-goals"];

impl GridLayout {
    /// A built-in layout by name.
    pub fn builtin(name: &str) -> Option<GridLayout> {
        let text = match name {
            "absorbing" => ABSORBING,
            "two-goals" => TWO_GOALS,
            _ => return None,
        };
        Some(GridLayout::parse(text).expect("built-in layouts are valid"))
    }

    /// Parses a layout text.
    pub fn parse(text: &str) -> Result<GridLayout, LayoutError> {
        let mut rows: Vec<&str> = text.lines().map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
        while rows.last().is_some_and(|r| r.trim().is_empty()) {
            rows.pop();
        }
        let Some(first) = rows.first() else {
            return Err(LayoutError::Empty);
        };
        let width = first.chars().count();
        if width == 0 {
            return Err(LayoutError::Empty);
        }
        let mut cells = Vec::with_capacity(width * rows.len());
        let mut start: Option<(usize, (usize, usize))> = None;
        for (r, row) in rows.iter().enumerate() {
            let n = row.chars().count();
            if n != width {
                return Err(LayoutError::RaggedRow {
                    line: r + 1,
                    width: n,
                    expected: width,
                });
            }
            for (c, ch) in row.chars().enumerate() {
                let cell = Cell::from_char(ch).ok_or(LayoutError::UnknownChar {
                    line: r + 1,
                    column: c + 1,
                    found: ch,
                })?;
                if cell == Cell::Start {
                    if let Some((_, first)) = start {
                        return Err(LayoutError::TwoStarts {
                            first,
                            second: (r + 1, c + 1),
                        });
                    }
                    start = Some((cells.len(), (r + 1, c + 1)));
                }
                cells.push(cell);
            }
        }
        let (start, _) = start.ok_or(LayoutError::NoStart)?;
        if !cells.iter().any(|c| c.is_goal()) {
            return Err(LayoutError::NoGoal);
        }
        Ok(GridLayout {
            width,
            height: rows.len(),
            cells,
            start,
        })
    }

    /// `(row, column)` of a state, 0-based.
    pub fn coords(&self, state: usize) -> (usize, usize) {
        (state / self.width, state % self.width)
    }

    /// The layout as text, one row per line.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity((self.width + 1) * self.height);
        for row in self.cells.chunks(self.width) {
            s.extend(row.iter().map(|c| c.to_char()));
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_have_the_promised_shape() {
        let a = GridLayout::builtin("absorbing").unwrap();
        let (r, c) = a.coords(a.start);
        assert_eq!(
            a.cells[(r + 1) * a.width + c + 1],
            Cell::Absorbing,
            "X diagonally south-east of S"
        );
        let t = GridLayout::builtin("two-goals").unwrap();
        assert_eq!(t.cells.iter().filter(|c| **c == Cell::AbsorbingGoal).count(), 1);
        assert_eq!(t.cells.iter().filter(|c| **c == Cell::Goal).count(), 1);
        assert!(GridLayout::builtin("maze").is_none());
        assert_eq!(GridLayout::parse(&a.to_text()).unwrap(), a);
    }

    #[test]
    fn malformed_layouts_are_named() {
        assert_eq!(GridLayout::parse(""), Err(LayoutError::Empty));
        assert_eq!(GridLayout::parse("\n\n"), Err(LayoutError::Empty));
        assert_eq!(GridLayout::parse("..G\n..."), Err(LayoutError::NoStart));
        assert_eq!(
            GridLayout::parse("S.G\n.S."),
            Err(LayoutError::TwoStarts {
                first: (1, 1),
                second: (2, 2)
            })
        );
        assert_eq!(
            GridLayout::parse("S.G\n....\n"),
            Err(LayoutError::RaggedRow {
                line: 2,
                width: 4,
                expected: 3
            })
        );
        assert_eq!(
            GridLayout::parse("S.G\n.?."),
            Err(LayoutError::UnknownChar {
                line: 2,
                column: 2,
                found: '?'
            })
        );
        assert_eq!(GridLayout::parse("S..\n..."), Err(LayoutError::NoGoal));
        let e = GridLayout::parse("S.G\n.?.").unwrap_err().to_string();
        assert!(e.contains("'?'") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn windows_line_endings_and_trailing_blank_lines_are_fine() {
        let l = GridLayout::parse("S.G\r\n...\r\n\r\n").unwrap();
        assert_eq!((l.width, l.height, l.start), (3, 2, 0));
    }
}
