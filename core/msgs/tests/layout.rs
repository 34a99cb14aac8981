//! The layout contract: sizes, alignments and versioned type names are what the README
//! says, so a layout change is never silent.

use std::mem::{align_of, size_of};

use cdpr_msgs::{
    DriveFeedback, DriveSetpoint, Event, OperatorCommand, Stream, Telemetry, Truth, MESSAGE_LAYOUTS,
};
use iceoryx2::prelude::ZeroCopySend;

/// The iceoryx2 type name the derive produced (what services compare).
fn derived_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: `type_name` only returns a string literal; it is `unsafe` in the trait so
    // that implementors promise uniqueness, nothing a caller can violate.
    unsafe { <T as ZeroCopySend>::type_name() }
}

#[test]
fn sizes_and_alignments_are_the_documented_ones() {
    // (type, size, align) as documented in the README and the types' doc comments.
    assert_eq!(
        (size_of::<OperatorCommand>(), align_of::<OperatorCommand>()),
        (240, 8)
    );
    assert_eq!(
        (size_of::<DriveSetpoint>(), align_of::<DriveSetpoint>()),
        (152, 8)
    );
    assert_eq!(
        (size_of::<DriveFeedback>(), align_of::<DriveFeedback>()),
        (296, 8)
    );
    assert_eq!((size_of::<Telemetry>(), align_of::<Telemetry>()), (616, 8));
    assert_eq!((size_of::<Event>(), align_of::<Event>()), (88, 8));
    assert_eq!((size_of::<Truth>(), align_of::<Truth>()), (384, 8));

    assert_eq!(OperatorCommand::SIZE, size_of::<OperatorCommand>());
    assert_eq!(DriveSetpoint::SIZE, size_of::<DriveSetpoint>());
    assert_eq!(DriveFeedback::SIZE, size_of::<DriveFeedback>());
    assert_eq!(Telemetry::SIZE, size_of::<Telemetry>());
    assert_eq!(Event::SIZE, size_of::<Event>());
    assert_eq!(Truth::SIZE, size_of::<Truth>());
}

#[test]
fn type_names_match_the_derive_and_carry_a_version() {
    let derived = [
        derived_name::<OperatorCommand>(),
        derived_name::<DriveSetpoint>(),
        derived_name::<DriveFeedback>(),
        derived_name::<Telemetry>(),
        derived_name::<Event>(),
        derived_name::<Truth>(),
    ];
    for (layout, derived) in MESSAGE_LAYOUTS.iter().zip(derived) {
        assert_eq!(layout.type_name, derived, "TYPE_NAME differs from #[type_name]");
        let rest = layout
            .type_name
            .strip_prefix(&format!("cdpr/{}/v", layout.rust_name))
            .unwrap_or_else(|| panic!("{} is not cdpr/{}/v<N>", layout.type_name, layout.rust_name));
        assert!(
            !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()),
            "{}: version must be a number",
            layout.type_name
        );
    }
    let mut names: Vec<_> = MESSAGE_LAYOUTS.iter().map(|l| l.type_name).collect();
    names.dedup();
    assert_eq!(names.len(), MESSAGE_LAYOUTS.len(), "type names must be unique");
}

#[test]
fn readme_table_matches_the_code() {
    let readme = include_str!("../README.md");
    for layout in MESSAGE_LAYOUTS {
        let row = format!(
            "| `{}` | `{}` | {} | {} |",
            layout.rust_name, layout.type_name, layout.size, layout.align
        );
        assert!(readme.contains(&row), "README lacks the row {row}");
    }
}

#[test]
fn streams_carry_the_expected_types() {
    let expected = [
        OperatorCommand::TYPE_NAME,
        DriveSetpoint::TYPE_NAME,
        DriveFeedback::TYPE_NAME,
        Telemetry::TYPE_NAME,
        Event::TYPE_NAME,
        Truth::TYPE_NAME,
    ];
    assert_eq!(expected.len(), Stream::ALL.len());
    for (stream, name) in Stream::ALL.iter().zip(expected) {
        assert_eq!(stream.type_name(), name);
    }
}

#[test]
fn defaults_do_not_read_as_valid_states() {
    assert!(OperatorCommand::default().mode().is_err());
    let t = Telemetry::default();
    assert!(t.mode().is_err());
    assert!(t.safety_state().is_err());
    assert_eq!(t.commanded_orientation, cdpr_msgs::IDENTITY_QUATERNION);
    assert!(Event::default().kind().is_err());
    assert_eq!(DriveFeedback::default().tensions(), None);
    assert!(!DriveSetpoint::default().enabled());
}
