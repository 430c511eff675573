//! A URDF document read as a serial chain: from the root link through every
//! joint to the one leaf, each joint's `origin`, `axis` and `limit` as written.
//! Anything that is not a serial chain of revolute, continuous and fixed
//! joints is an error that names the joint (or link) and what it is.

use crate::error::SpecError;

/// One joint of the chain, its numbers as written (radians, metres).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Step {
    /// The joint's `name`.
    pub name: String,
    /// Revolute, continuous or fixed.
    pub kind: StepKind,
    /// `origin xyz` (default 0 0 0).
    pub xyz: [f64; 3],
    /// `origin rpy`: `R = Rz(yaw) Ry(pitch) Rx(roll)` (default 0 0 0).
    pub rpy: [f64; 3],
    /// `axis xyz` as written (default 1 0 0, as URDF says); not normalised.
    pub axis: [f64; 3],
    /// `limit lower upper` of a revolute joint.
    pub limit: Option<(f64, f64)>,
    /// The joint's `child` link.
    pub child: String,
}

/// What a step of the chain does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StepKind {
    /// `revolute`: limited by its `<limit>`.
    Revolute,
    /// `continuous`: unrestricted.
    Continuous,
    /// `fixed`: a constant transform, composed into the next origin.
    Fixed,
}

/// The chain from the root link to the leaf.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Chain {
    /// The `robot` element's `name`.
    pub name: Option<String>,
    /// The root link (parent of no joint's child).
    pub root: String,
    /// The joints, root first.
    pub steps: Vec<Step>,
}

fn err(field: impl Into<String>, reason: impl Into<String>) -> SpecError {
    SpecError::field(field, reason)
}

fn joint_field(name: &str) -> String {
    format!("joint \"{name}\"")
}

/// Three numbers from an attribute such as `xyz="0 0 0.36"`.
fn triple(joint: &str, what: &str, text: &str) -> Result<[f64; 3], SpecError> {
    let parts: Vec<&str> = text.split_whitespace().collect();
    let numbers: Option<Vec<f64>> = parts.iter().map(|p| p.parse::<f64>().ok()).collect();
    match numbers {
        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok([v[0], v[1], v[2]]),
        _ => Err(err(
            joint_field(joint),
            format!("{what} must be three finite numbers, got {text:?}"),
        )),
    }
}

/// A finite number from an attribute of `joint`.
fn number(joint: &str, what: &str, text: &str) -> Result<f64, SpecError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(err(
            joint_field(joint),
            format!("{what} must be a finite number, got {text:?}"),
        )),
    }
}

/// The first child element of `node` named `tag`.
fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// One `<joint>` element, and the name of its `parent` link.
fn step(j: roxmltree::Node<'_, '_>) -> Result<(Step, String), SpecError> {
    let name = j.attribute("name").unwrap_or("").to_string();
    let field = joint_field(&name);
    let kind = match j.attribute("type").unwrap_or("") {
        "revolute" => StepKind::Revolute,
        "continuous" => StepKind::Continuous,
        "fixed" => StepKind::Fixed,
        other => {
            return Err(err(
                field,
                format!(
                    "is a {other:?} joint; FTW reads serial chains of revolute and continuous joints (fixed joints between them are composed)"
                ),
            ))
        }
    };
    if kind != StepKind::Fixed && child(j, "mimic").is_some() {
        return Err(err(
            field,
            "has a <mimic>: its angle follows another joint's, which FTW cannot model (every joint is independent)",
        ));
    }
    let link = |tag: &str| -> Result<String, SpecError> {
        child(j, tag)
            .and_then(|c| c.attribute("link"))
            .map(str::to_string)
            .ok_or_else(|| err(joint_field(&name), format!("needs <{tag} link=\"...\"/>")))
    };
    let parent = link("parent")?;
    let child_link = link("child")?;
    let (mut xyz, mut rpy) = ([0.0; 3], [0.0; 3]);
    if let Some(o) = child(j, "origin") {
        if let Some(t) = o.attribute("xyz") {
            xyz = triple(&name, "origin xyz", t)?;
        }
        if let Some(t) = o.attribute("rpy") {
            rpy = triple(&name, "origin rpy", t)?;
        }
    }
    let axis = match child(j, "axis").and_then(|a| a.attribute("xyz")) {
        Some(t) => triple(&name, "axis xyz", t)?,
        None => [1.0, 0.0, 0.0],
    };
    let limit = match (kind, child(j, "limit")) {
        (StepKind::Revolute, Some(l)) => {
            let lower = number(&name, "limit lower", l.attribute("lower").unwrap_or("0"))?;
            let upper = number(&name, "limit upper", l.attribute("upper").unwrap_or("0"))?;
            if lower > upper {
                return Err(err(
                    field,
                    format!("limit lower must be <= upper, got lower {lower} > upper {upper}"),
                ));
            }
            Some((lower, upper))
        }
        (StepKind::Revolute, None) => {
            return Err(err(
                field,
                "a revolute joint needs <limit lower=\"...\" upper=\"...\"/> (radians); an unlimited one is type \"continuous\"",
            ))
        }
        _ => None,
    };
    Ok((
        Step {
            name,
            kind,
            xyz,
            rpy,
            axis,
            limit,
            child: child_link,
        },
        parent,
    ))
}

/// Reads URDF text as a serial chain (see the module docs).
pub(crate) fn read_chain(text: &str) -> Result<Chain, SpecError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        SpecError::Field {
            file: None,
            line: Some(pos.row as usize),
            field: "urdf".to_string(),
            reason: format!("malformed XML: {e}"),
        }
    })?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(err(
            "urdf",
            format!(
                "the document's root element is <{}>, not <robot>: not a URDF",
                robot.tag_name().name()
            ),
        ));
    }
    // A xacro file holds macros that expand to a URDF; read as it is, its
    // joints would be missed or half-read.
    if robot.descendants().any(|n| {
        n.tag_name()
            .namespace()
            .is_some_and(|ns| ns.contains("xacro"))
    }) {
        return Err(err(
            "urdf",
            "this is a xacro file (macros that expand to a URDF): expand it first, e.g. `xacro arm.urdf.xacro > arm.urdf`",
        ));
    }
    let links: Vec<String> = robot
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "link")
        .map(|l| l.attribute("name").unwrap_or("").to_string())
        .collect();
    let mut joints = Vec::new();
    for j in robot
        .children()
        .filter(|c| c.is_element() && c.tag_name().name() == "joint")
    {
        joints.push(step(j)?);
    }
    // The root: the one link that is no joint's child.
    let roots: Vec<&String> = links
        .iter()
        .filter(|l| !joints.iter().any(|(s, _)| &s.child == *l))
        .collect();
    let root = match roots.as_slice() {
        [one] => (*one).clone(),
        [] => {
            return Err(err(
                "urdf",
                "no root link: every link is some joint's child",
            ))
        }
        many => {
            return Err(err(
                "urdf",
                format!(
                    "{} root links ({}): a serial chain has one link that is no joint's child",
                    many.len(),
                    many.iter()
                        .map(|l| format!("\"{l}\""))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ))
        }
    };
    let mut steps = Vec::new();
    let mut at = root.clone();
    loop {
        let next: Vec<&(Step, String)> = joints.iter().filter(|(_, p)| *p == at).collect();
        match next.as_slice() {
            [] => break,
            [(s, _)] => {
                if steps.iter().any(|t: &Step| t.child == s.child) {
                    return Err(err(joint_field(&s.name), "closes a loop in the chain"));
                }
                steps.push(s.clone());
                at = s.child.clone();
            }
            [(first, _), (second, _), ..] => {
                return Err(err(
                    joint_field(&second.name),
                    format!(
                        "link \"{at}\" branches: joints \"{}\" and \"{}\" both have it as parent; FTW reads serial chains",
                        first.name, second.name
                    ),
                ))
            }
        }
    }
    if let Some((s, _)) = joints.iter().find(|(s, _)| !steps.contains(s)) {
        return Err(err(
            joint_field(&s.name),
            format!("is not on the chain from the root link \"{root}\": FTW reads serial chains"),
        ));
    }
    Ok(Chain {
        name: robot.attribute("name").map(str::to_string),
        root,
        steps,
    })
}
