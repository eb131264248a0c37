//! Services someone else created are not balbot's: a state, torque or
//! command service pre-created with a second publisher slot, or without
//! balbot's attribute, is refused by the plant and the controller before
//! any torque flows, with a message naming the setting (exit 2).

mod common;

use balbot_wire::services::{
    ServiceNames, COMMAND_BUFFER, HISTORY_SIZE, MAX_NODES, MAX_SUBSCRIBERS, SUBSCRIBER_BUFFER, WIRE_ATTRIBUTE_KEY,
    WIRE_ATTRIBUTE_VALUE,
};
use balbot_wire::{MotionCommand, StateSample, TorqueCommand};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::time::Duration;

/// A squatter's service: balbot's payload type and QoS (`buffer` as the
/// service has it), but two publisher slots, and (when `attribute`)
/// balbot's attribute, so only the slot count tells.
fn squat<T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
    buffer: usize,
    attribute: bool,
) -> PortFactory<ipc::Service, T, ()> {
    let builder = node
        .service_builder(&name.try_into().unwrap())
        .publish_subscribe::<T>()
        .max_publishers(2)
        .max_subscribers(MAX_SUBSCRIBERS)
        .history_size(if buffer == COMMAND_BUFFER { COMMAND_BUFFER } else { HISTORY_SIZE })
        .subscriber_max_buffer_size(buffer)
        .enable_safe_overflow(true)
        .max_nodes(MAX_NODES);
    let mut spec = AttributeSpecifier::new();
    if attribute {
        spec = spec.define(&WIRE_ATTRIBUTE_KEY.try_into().unwrap(), &WIRE_ATTRIBUTE_VALUE.try_into().unwrap()).unwrap();
    }
    builder.create_with_attributes(&spec).unwrap()
}

fn refused(binary: &str, args: &[&str], setting: &str, service: &str) {
    let child = common::spawn(binary, args);
    let o = common::finish(child, Duration::from_secs(30));
    let err = common::stderr(&o);
    println!("{binary}: {}", err.trim());
    assert_eq!(o.status.code(), Some(2), "{binary} should refuse: {err}");
    assert!(
        err.contains(setting) && err.contains(service),
        "{binary}: the message names {setting} on {service}: {err}"
    );
}

#[test]
fn services_precreated_with_a_second_publisher_slot_are_refused_by_name() {
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    for which in ["state", "torque", "command"] {
        let inst = common::unique_instance(&format!("squat-{which}"));
        let names = ServiceNames::new(&inst).unwrap();
        let _held: Box<dyn std::any::Any> = match which {
            "state" => Box::new(squat::<StateSample>(&node, &names.state, SUBSCRIBER_BUFFER, true)),
            "torque" => Box::new(squat::<TorqueCommand>(&node, &names.torque, SUBSCRIBER_BUFFER, true)),
            _ => Box::new(squat::<MotionCommand>(&node, &names.command, COMMAND_BUFFER, true)),
        };
        let service = format!("balbot/{inst}/{which}");
        // The controller opens the command service when it runs outer loops.
        let scenario = if which == "command" { "velocity-steps" } else { "balance-body" };
        refused("balbot-controller", &[scenario, "--instance", &inst], "max_publishers = 2", &service);
        if which != "command" {
            // The command service is the controller's alone; the plant never opens it.
            refused(
                "balbot-plant",
                &["balance-body", "--instance", &inst, "--startup-timeout", "5", "--no-trajectory"],
                "max_publishers = 2",
                &service,
            );
        }
    }
}

/// A standalone controller facing a squatted state service (made by
/// another program: no balbot attribute) never answers it.
#[test]
fn a_standalone_controller_refuses_a_state_service_it_did_not_make() {
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let inst = common::unique_instance("squat-attr");
    let names = ServiceNames::new(&inst).unwrap();
    let state = squat::<StateSample>(&node, &names.state, SUBSCRIBER_BUFFER, false);
    let publisher = state.publisher_builder().create().unwrap();
    publisher.send_copy(StateSample::default()).unwrap();
    refused("balbot-controller", &["balance-body", "--instance", &inst], "balbot attribute", &names.state);
}
