scenario:
  name: case
  duration: 5.0
contacts:
  left_foot: {body: l_foot}
  right_foot: {body: r_foot}
tasks:
  balance:
    kind: com
    axes: xy
  reach:
    kind: frame
    frame: l_hand
    position: {target: [0.3, 0.1, 0.8], duration: 1.0}
    level: 1
    x:
      - x:
        - x:
          - x:
            - x:
              - x:
                - x:
                  - x:
                    - x:
                      - x:
                        - x:
                          - x:
                            - x:
                              - x:
                                - x:
                                  - x:
                                    - x:
                                      - x:
                                        - x:
                                          - x:
                                            - x:
                                              - x:
                                                - x:
                                                  - x:
                                                    - x:
                                                      - x:
                                                        - x:
                                                          - x:
                                                            - x:
                                                              - x:
                                                                - x:
                                                                  - x:
                                                                    - x:
                                                                      - x:
                                                                        - x:
                                                                          - x:
                                                                            - x:
                                                                              - x:
                                                                                - x:
                                                                                  - x:
                                                                                    - x:
                                                                                      - x:
                                                                                        - x:
                                                                                          - x:
                                                                                            - x:
                                                                                              - x:
                                                                                                - x:
                                                                                                  - x:
                                                                                                    - x:
                                                                                                      - x:
                                                                                                        - x:
                                                                                                          - x:
                                                                                                            - x:
                                                                                                              - x:
                                                                                                                - x:
                                                                                                                  - x:
                                                                                                                    - x:
                                                                                                                      - x:
                                                                                                                        - x:
                                                                                                                          - x:
                                                                                                                            - x:
                                                                                                                              - x:
                                                                                                                                - x:
                                                                                                                                  - x:
                                                                                                                                    - x:
                                                                                                                                      - x:
                                                                                                                                        - x:
                                                                                                                                          - x:
                                                                                                                                            - x:
                                                                                                                                              - x:
                                                                                                                                                - x:
                                                                                                                                                    1
